"""Make the shared fixture module (dense_fixtures.py) importable from the sensor tests."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
