import sys

from tricmotion.cli import main

sys.exit(main())
