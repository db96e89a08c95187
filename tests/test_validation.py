"""Input checks: what is accepted, how it is normalised, and the messages for what is not."""

from __future__ import annotations

import numpy as np
import pytest

from segpromp import _validation as v
from segpromp.exceptions import ValidationError


def test_check_demonstrations_forms() -> None:
    stacked = np.zeros((3, 10, 2))
    demos = v.check_demonstrations(stacked)
    assert demos.n_demos == 3 and demos.n_dims == 2 and demos.stacked is stacked
    single = v.check_demonstrations(np.zeros(10))
    assert single.n_demos == 1 and single.n_dims == 1 and single.input_shape == (10,)
    ragged = v.check_demonstrations([np.zeros((10, 2)), np.zeros((7, 2))])
    assert ragged.stacked is None and ragged.input_shape is None
    assert [p.shape for p in ragged.phases] == [(10,), (7,)]
    scalars = v.check_demonstrations([0.0, 1.0, 2.0])
    assert scalars.n_demos == 1 and scalars.trajectories[0].shape == (3, 1)


def test_check_phase() -> None:
    np.testing.assert_array_equal(v.check_phase(v.phase_grid(3)), [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(v.check_phase(0.25), [0.25])
    np.testing.assert_array_equal(v.check_phase(None, default_steps=2), [0.0, 1.0])
    with pytest.raises(ValidationError, match=r"phase_grid\(3\)"):
        v.check_phase(3)
    with pytest.raises(ValidationError, match="n_steps must be >= 1"):
        v.phase_grid(0)
    with pytest.raises(ValidationError, match="empty"):
        v.check_phase(np.array([]))


def test_check_variance_forms() -> None:
    np.testing.assert_array_equal(v.check_variance(0.5, 2, 2), 0.5 * np.eye(4))
    np.testing.assert_array_equal(v.check_variance([1.0, 2.0], 2, 2), np.diag([1, 1, 2, 2]))
    np.testing.assert_array_equal(v.check_variance(np.eye(2), 2, 2), np.eye(4))
    with pytest.raises(ValidationError, match="positive semi-definite"):
        v.check_variance(np.array([[1.0, 2.0], [2.0, 1.0]]), 1, 2)
    with pytest.raises(ValidationError, match="shape"):
        v.check_variance(np.ones(5), 2, 2)


def test_scalar_checks_name_the_argument() -> None:
    with pytest.raises(ValidationError, match="k must be an integer, got 1.5"):
        v.check_int(1.5, "k")
    with pytest.raises(ValidationError, match="flag must be an integer"):
        v.check_int(True, "flag")
    with pytest.raises(ValidationError, match="s must be > 0"):
        v.check_real(0.0, "s", minimum=0.0, strict=True)
    with pytest.raises(ValidationError, match="dims must not repeat"):
        v.check_dims([0, 0], 3)
