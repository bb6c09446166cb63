"""EN 12299 mean comfort and classes."""
import numpy as np
import pytest

from trc_monitor.base.errors import InputError
from trc_monitor.comfort.standards import mean_comfort_nmv, nmv_class


def test_nmv_of_constant_terms():
    # each P95 of a constant series is the constant: N_MV = 6 sqrt(x^2 + y^2 + z^2)
    got = mean_comfort_nmv(np.full(60, 0.1), np.full(60, 0.2), np.full(60, 0.2))
    assert got == pytest.approx(6 * 0.3, rel=1e-12)


def test_nmv_uses_the_95th_percentile():
    ramp = np.linspace(0.0, 1.0, 101)     # P95 (linear interpolation) = 0.95
    assert mean_comfort_nmv(ramp, np.zeros(101), np.zeros(101)) == pytest.approx(6 * 0.95)


@pytest.mark.parametrize('value,label', [(0.5, 'very comfortable'), (1.5, 'comfortable'),
                                         (3.0, 'medium'), (4.5, 'uncomfortable'),
                                         (5.0, 'very uncomfortable')])
def test_nmv_classes(value, label):
    assert nmv_class(value) == label


def test_bad_nmv_inputs():
    with pytest.raises(InputError, match='cc_y_mps2'):
        mean_comfort_nmv([0.1], [], [0.1])
    with pytest.raises(InputError, match='negative'):
        mean_comfort_nmv([0.1], [-0.1], [0.1])
    with pytest.raises(InputError, match='nmv=-1'):
        nmv_class(-1.0)
