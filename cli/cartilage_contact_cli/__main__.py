"""``python -m cartilage_contact_cli``."""

import sys

from . import main

sys.exit(main())
