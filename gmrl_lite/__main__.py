"""`python -m gmrl_lite ...`: see `gmrl_lite.cli`."""

import sys

from gmrl_lite.cli import main

sys.exit(main())
