import numpy as np
import pytest

from usan_gym.agents.paccet import paccet_scores, pareto_front_mask, radial_transform, weighted_sum_scores

DESIGN_X = np.array([[0.0, 1.0], [0.8, 0.8], [1.0, 0.0], [0.9, 0.9], [1.0, 1.0]])  # A..E


def test_design_test_vector_unit_weights():
    s = paccet_scores(DESIGN_X)
    np.testing.assert_allclose(s, [1.0, 1.0, 1.0, 1.125, 1.25], atol=2e-3)
    # A plain sum would never pick B; PaCcET ties it with A and C.
    assert np.argmin(DESIGN_X.sum(axis=1)) != 1
    assert s[1] == pytest.approx(s[0], abs=1e-12)


def test_design_test_vector_weighted():
    s = paccet_scores(DESIGN_X, np.array([0.4, 1.0]))
    np.testing.assert_allclose(s, [0.999, 0.70, 0.40, 0.79, 0.87], atol=0.01)
    assert np.argmin(s) == 2


def test_pareto_front_mask_basic_and_duplicates():
    np.testing.assert_array_equal(pareto_front_mask(DESIGN_X), [True, True, True, False, False])
    x = np.array([[1.0, 1.0], [1.0, 1.0], [2.0, 2.0], [1.0, 2.0]])
    np.testing.assert_array_equal(pareto_front_mask(x), [True, True, False, False])
    assert pareto_front_mask(np.zeros((0, 3))).shape == (0,)


def _random_problem(rng, n=60, k=3):
    return rng.normal(size=(n, k)) * rng.uniform(0.1, 10.0, k) + rng.uniform(-5, 5, k)


def test_front_scores_one_dominated_more():
    rng = np.random.default_rng(3)
    for k in (2, 3, 5):
        x = _random_problem(rng, 80, k)
        front = pareto_front_mask(x)
        s = paccet_scores(x)
        np.testing.assert_allclose(s[front], 1.0, atol=1e-9)
        assert np.all(s[~front] > 1.0 + 1e-9)


def test_invariant_to_scaling_and_shifting_each_objective():
    rng = np.random.default_rng(4)
    x = _random_problem(rng, 50, 3)
    w = np.array([0.2, 1.0, 3.0])
    base = paccet_scores(x, w)
    scaled = x * np.array([1e-3, 7.0, 250.0]) + np.array([100.0, -3.0, 0.5])
    np.testing.assert_allclose(paccet_scores(scaled, w), base, rtol=1e-9, atol=1e-9)


def test_constant_columns_dropped():
    x = DESIGN_X.copy()
    with_const = np.column_stack([x[:, 0], np.full(5, 3.3), x[:, 1]])
    np.testing.assert_allclose(paccet_scores(with_const, [0.4, 123.0, 1.0]), paccet_scores(x, [0.4, 1.0]))


def test_all_constant_and_single_candidate():
    s = paccet_scores(np.ones((7, 3)))
    assert s.shape == (7,) and np.all(s == s[0]) and np.isfinite(s).all()
    s1 = paccet_scores(np.array([[0.3, 4.0]]))
    assert s1.shape == (1,) and np.isfinite(s1).all()
    assert paccet_scores(np.zeros((0, 2))).shape == (0,)


def test_ties_get_equal_scores():
    x = np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [2.0, 2.0], [2.0, 2.0]])
    s = paccet_scores(x)
    assert s[0] == s[1] and s[3] == s[4]
    assert s[3] > s[0]


def test_constant_on_front_uses_candidates_range():
    # objective 1 is constant (0) on the front {A} but varies over the candidates
    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 5.0], [2.0, 2.0]])
    s = paccet_scores(x)
    assert np.isfinite(s).all()
    # B and C are dominated but lie on the boundary of A's dominated region (they share A's value in one
    # objective): the radial transform maps them onto the hyperplane too; D lies strictly inside it.
    np.testing.assert_allclose(s[:3], 1.0, atol=1e-12)
    assert s[3] > 1.0 + 1e-6
    # invariance still holds with the fallback normalization
    np.testing.assert_allclose(paccet_scores(x * [3.0, 0.01] + [1.0, 2.0]), s, rtol=1e-9)


def test_zero_vector_and_never_nan():
    front = np.array([[0.5, 1.0], [1.0, 0.5]])
    out = radial_transform(np.array([[0.0, 0.0], [0.5, 1.0], [1.0, 1.0]]), front)
    assert np.isfinite(out).all()
    np.testing.assert_array_equal(out[0], [0.0, 0.0])
    assert out[1].sum() == pytest.approx(1.0)
    rng = np.random.default_rng(5)
    x = np.round(rng.normal(size=(200, 4)), 1)  # many exact ties
    assert np.isfinite(paccet_scores(x)).all()


def test_deterministic():
    rng = np.random.default_rng(6)
    x = _random_problem(rng, 100, 4)
    np.testing.assert_array_equal(paccet_scores(x), paccet_scores(x.copy()))


def test_bad_input_raises():
    with pytest.raises(ValueError):
        paccet_scores(np.array([[np.nan, 1.0]]))
    with pytest.raises(ValueError):
        paccet_scores(np.ones((3, 2)), np.ones(3))
    with pytest.raises(ValueError):
        paccet_scores(np.ones((2, 2, 2)))
    with pytest.raises(ValueError):
        weighted_sum_scores(np.ones((3, 2)), np.array([-1.0, 1.0]))


def test_weighted_sum_scores():
    s = weighted_sum_scores(DESIGN_X)
    np.testing.assert_allclose(s, DESIGN_X.sum(axis=1))  # already in [0, 1]
    x = np.column_stack([DESIGN_X[:, 0] * 10 + 3, np.full(5, 2.0)])
    np.testing.assert_allclose(weighted_sum_scores(x, [2.0, 5.0]), 2.0 * DESIGN_X[:, 0])
    np.testing.assert_allclose(weighted_sum_scores(x, [1.0, 1.0], normalize=False), x.sum(axis=1))
