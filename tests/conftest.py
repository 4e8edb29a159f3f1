import os

from hypothesis import HealthCheck, settings

# The reference model is slow by design: no per-example deadline, and a bounded example count.
settings.register_profile(
    "default", deadline=None, max_examples=int(os.environ.get("IFPROC_HYPOTHESIS_EXAMPLES", "40")),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)
settings.load_profile("default")
