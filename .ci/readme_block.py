"""The bash block under one README.md heading, verbatim: tests/test_examples.py checks that
.ci/run runs README's Tests and Quick start commands as written.

Usage: python .ci/readme_block.py "Quick start"   (prints the block)
"""

import re
import sys
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def block_under(heading: str, text: str) -> str:
    """The first ```bash block after the line ``## heading``."""
    match = re.search(rf"^## {re.escape(heading)}\n(.*?)^```bash\n(.*?)^```", text,
                      flags=re.M | re.S)
    if match is None:
        raise SystemExit(f"{README}: expected a ```bash block under '## {heading}'")
    return match.group(2)


if __name__ == "__main__":
    sys.stdout.write(block_under(sys.argv[1], README.read_text()))
