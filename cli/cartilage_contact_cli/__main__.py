"""``python -m cartilage_contact_cli``."""

import sys

from .cli import main

sys.exit(main())
