"""``python -m tsa_topp.analysis.cli`` is ``tsa-topp``."""
import sys

from .main import main

sys.exit(main())
