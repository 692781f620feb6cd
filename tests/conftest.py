import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from hypothesis import settings  # noqa: E402

# the default profile draws the same examples on every machine and every run (derandomized): a
# property that fails only on some random draw would make the suite fail here and pass there; the
# slow profile explores new draws each run
settings.register_profile("fast", max_examples=20, deadline=None, derandomize=True)
settings.register_profile("slow", max_examples=500, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "fast"))
