"""`python -m mjx_biped.tools.campaign ...` (mjx_biped.tools.campaign.cli)."""

import sys

from mjx_biped.tools.campaign.cli import main

sys.exit(main())
