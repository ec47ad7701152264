import os

import matplotlib

matplotlib.use("Agg")

# CI sets MSSLAM_REQUIRE_ALL=1: a test that needs an external tool must fail, not skip.
REQUIRE_ALL = os.environ.get("MSSLAM_REQUIRE_ALL") == "1"
