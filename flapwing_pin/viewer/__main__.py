"""``python -m flapwing_pin.viewer``: a meshcat server on 127.0.0.1 only (see :mod:`.server`)."""

import sys

from .server import main

sys.exit(main())
