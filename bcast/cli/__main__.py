from bcast.cli import main
import sys

sys.exit(main())
