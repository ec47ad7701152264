"""One module per ``msslam-teach`` subcommand (see :mod:`msslam_teach.cli`)."""
