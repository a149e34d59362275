import sys

from learch.cli import main

sys.exit(main())
