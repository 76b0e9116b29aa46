import pytest

from telegait.simulate import RealismConfig, SessionConfig, simulate_session


@pytest.fixture(scope="package")
def short_session():
    """One pass from the line centre (about 6 s), default realism."""
    return simulate_session(SessionConfig(seed=3, n_passes=1, static_s=1.0))


@pytest.fixture(scope="package")
def ideal_session():
    return simulate_session(
        SessionConfig(seed=3, n_passes=1, static_s=1.0, realism=RealismConfig.ideal())
    )


@pytest.fixture(scope="package")
def hemi_session():
    return simulate_session(SessionConfig(seed=4, gait="hemiparetic", n_passes=2, static_s=1.0))
