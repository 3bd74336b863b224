"""pyswarms must not reconfigure the caller's logging or write report.log."""

import logging
import os
import subprocess
import sys


def test_pso_leaves_logging_and_cwd_alone(tmp_path):
    code = (
        "import logging, os\n"
        "from eorinfer.design.pso import PSO, _quiet_pyswarms\n"
        "with _quiet_pyswarms():\n"
        "    from pyswarms.backend.topology import Star\n"
        "    Star()\n"
        "print(len(logging.getLogger().handlers), os.path.exists('report.log'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True)
    assert out.stdout.split() == ["0", "False"]
    assert not os.listdir(tmp_path)
    assert logging.getLogger().level == logging.WARNING
