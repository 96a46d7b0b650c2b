"""The benchmark of BENCHMARKS.md: ``python benchmarks/run.py [--quick] [--out FILE]``.

The same as ``redundancy bench`` (see redundancy/harness/scenes.py for what each row measures).
"""

import sys

from redundancy.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
