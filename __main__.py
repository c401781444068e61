"""`python -m indirect_spotlights bake INPUT.blend --output OUTPUT.blend ...` (bpy module)."""

import sys

from .cli import main

sys.exit(main(sys.argv[1:]))
