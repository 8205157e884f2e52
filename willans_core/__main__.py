"""``python -m willans_core``: the command line."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while numpy loads: the same one line and status as during a command
    print("interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
