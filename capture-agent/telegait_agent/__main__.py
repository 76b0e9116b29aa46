"""``python -m telegait_agent``: the same as the ``telegait-agent`` command."""

import sys

from telegait_agent.cli import main

sys.exit(main())
