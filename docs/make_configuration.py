"""Write docs/configuration.md from the configuration classes.

    python docs/make_configuration.py          # rewrite the file
    python docs/make_configuration.py --check  # exit 1 if the file is out of date

The text is :func:`eorinfer.config.reference.reference_markdown` (key, type, library default,
quick-start value, unit and meaning of every setting, read from the ``setting(...)`` metadata);
``tests/unit/test_config_reference.py`` checks the committed file equals a fresh generation.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from eorinfer.config.reference import reference_markdown

TARGET = Path(__file__).resolve().parent / "configuration.md"


def main(argv: list[str] | None = None) -> int:
    """Write (or, with ``--check``, compare) ``docs/configuration.md``; the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="only compare: exit 1 if the committed file differs")
    args = parser.parse_args(argv)
    text = reference_markdown()
    if args.check:
        same = TARGET.is_file() and TARGET.read_text(encoding="utf-8") == text
        print(f"{TARGET}: {'up to date' if same else 'out of date'}")
        return 0 if same else 1
    TARGET.write_text(text, encoding="utf-8")
    print(f"wrote {TARGET} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
