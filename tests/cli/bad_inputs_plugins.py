"""Bad-input rows: plug-in names that are unknown or do not import (exit 2, key named)."""

CASES = [
    ("plugin-signal-unknown", ["config", "--set", "signal.model=tahn"],
     "signal.model = 'tahn'", None, {}),
    ("plugin-signal-no-module", ["fit", "--set", "signal.model=no_such_pkg_q:Model",
                                 "{tmp}/tiny.toml", "--out", "{out}"],
     "signal.model = 'no_such_pkg_q:Model'", lambda tmp: (tmp / "tiny.toml").write_text(
         '[beam]\nkind = "gaussian"\n'), {}),
    ("plugin-foreground-bad-path", ["config", "--set", "foreground.model=eorinfer:NoSuch"],
     "has no 'NoSuch'", None, {}),
    ("plugin-beam-malformed", ["config", "--set", "beam.kind=pkg.mod:"],
     "beam.kind = 'pkg.mod:'", None, {}),
    ("plugin-sampler-unknown", ["config", "--set", "sampler.name=polychord"],
     "sampler.name = 'polychord'", None, {}),
]
