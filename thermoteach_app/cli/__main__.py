import sys

from thermoteach_app.cli import main

sys.exit(main())
