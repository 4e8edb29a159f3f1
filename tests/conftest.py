"""Suite-wide settings and fixtures: the hypothesis profile and the repository's fixtures/ folder.

Test modules never import this file: what they need from it comes as fixtures.  The paths are
computed once here, the one place that knows where fixtures/ lies relative to the tests.
"""

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# The reference model is slow by design: no per-example deadline, and a bounded example count.
settings.register_profile(
    "default",
    deadline=None,
    max_examples=int(os.environ.get("IFPROC_HYPOTHESIS_EXAMPLES", "40")),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)
settings.load_profile("default")

FIXTURES_DIR = Path(__file__).resolve().parent.parent / "fixtures"

# The default scenario cut to 8 antennas, one pol, 0.3 ms: `ifproc run` in ~3 s.
SMALL_LEO_TOML = """[scenario]
kind = "leo"
name = "small"
n_antennas = 8
pols = ["X"]
settle_ms = 0.1
window_ms = 0.2
tone_spacing_hz = 1e6
tone_span_hz = 4e6
"""
GOLDEN_FILES = sorted((FIXTURES_DIR / "golden").glob("*.mcap"))


@pytest.fixture(scope="session")
def small_leo_toml() -> str:
    """The text of a small LEO scenario file (the default cut to 8 antennas, one pol, 0.3 ms)."""
    return SMALL_LEO_TOML


@pytest.fixture(scope="session")
def tiny_leo(small_leo_toml, tmp_path_factory) -> str:
    """The small LEO scenario written as a TOML file (its path)."""
    p = tmp_path_factory.mktemp("scenario") / "tiny.toml"
    p.write_text(small_leo_toml)
    return str(p)


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    """The repository's fixtures/ folder (regression data the bits are checked against)."""
    return FIXTURES_DIR


@pytest.fixture(scope="session")
def golden_files() -> list[Path]:
    """Every golden recording, fixtures/golden/*.mcap, sorted by name."""
    return list(GOLDEN_FILES)


@pytest.fixture(params=GOLDEN_FILES, ids=lambda p: p.stem)
def golden_file(request) -> Path:
    """Each golden recording in turn (the test runs once per file, named by its stem)."""
    return request.param


@pytest.fixture(scope="session")
def ci_mcap(fixtures_dir) -> str:
    """fixtures/golden/ci.mcap, the small recording the CLI tests export from and verify against."""
    return str(fixtures_dir / "golden" / "ci.mcap")
