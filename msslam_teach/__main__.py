"""``python -m msslam_teach`` is the same as the ``msslam-teach`` command."""

from msslam_teach.cli import main

raise SystemExit(main())
