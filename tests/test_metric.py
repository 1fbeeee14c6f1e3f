"""Metric families, the safe expression parser and positive-definiteness checks."""

import math

import numpy as np
import pytest

from aseleaf import metric as M
from aseleaf.errors import InputError

Y = np.linspace(0.0, 30.0, 41)


@pytest.mark.parametrize(
    "m, expected",
    [
        (M.Linear(sqrt_g0=1.2, R=50.0), lambda y: 1.2 * (1 - y / 50.0)),
        (M.Exponentials([(0.7, 12), (0.3, 36)]),
         lambda y: 0.7 * np.exp(-y / 12) + 0.3 * np.exp(-y / 36)),
        (M.Inverse(k=0.5), lambda y: 1 / (1 + y / 2)),
        (M.parse("0.7*exp(-y/12) + 0.3*exp(-y/36)"),
         lambda y: 0.7 * np.exp(-y / 12) + 0.3 * np.exp(-y / 36)),
    ],
)
def test_families_values_and_tensor(m, expected):
    gxx, gxy, gyy = m.tensor(np.zeros_like(Y), Y)
    np.testing.assert_allclose(np.sqrt(gxx), expected(Y), rtol=1e-13)
    assert np.all(gxy == 0) and np.all(gyy == 1)


@pytest.mark.parametrize("m", [M.Linear(1.0, 20.0), M.Exponentials([(0.7, 12), (0.3, 36)]),
                               M.Inverse(2 * math.pi / 300)])
def test_exact_derivatives_match_finite_differences(m):
    y = np.linspace(0.0, 10.0, 11)
    h1, h2 = 1e-5, 1e-3
    fd1 = (m.sqrt_gxx(y + h1) - m.sqrt_gxx(y - h1)) / (2 * h1)
    fd2 = (m.sqrt_gxx(y + h2) - 2 * m.sqrt_gxx(y) + m.sqrt_gxx(y - h2)) / h2**2
    np.testing.assert_allclose(m.dsqrt_gxx(y), fd1, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(m.d2sqrt_gxx(y), fd2, rtol=1e-5, atol=1e-9)


def test_gaussian_curvature_of_inverse_metric():
    # K = -(1/s) s'' with s = 1/(1+ky): s'' = 2k²/(1+ky)³, so K = -2k²/(1+ky)²
    k, y = 0.5, np.array([0.0, 1.0, 3.0])
    np.testing.assert_allclose(M.Inverse(k).gaussian_curvature(y), -2 * k**2 / (1 + k * y) ** 2)


def test_table_interpolates_smoothly_and_refuses_extrapolation():
    y = np.linspace(0, 10, 21)
    t = M.Table(y, np.exp(-y / 5))
    yy = np.linspace(0.1, 9.9, 50)
    np.testing.assert_allclose(t.sqrt_gxx(yy), np.exp(-yy / 5), rtol=2e-5)
    np.testing.assert_allclose(t.dsqrt_gxx(yy), -np.exp(-yy / 5) / 5, rtol=2e-3)
    with pytest.raises(InputError, match="row y = 11"):
        t.check(np.zeros(1), np.array([11.0]))


def test_edge_stretch_is_one_exponential_term_over_rest():
    m = M.from_dict({"kind": "edge", "s": 3.0, "ell": 8.0})
    y = np.linspace(0, 40, 9)
    np.testing.assert_allclose(m.sqrt_gxx(y), 1 + 2.0 * np.exp(-y / 8.0), rtol=1e-15)
    np.testing.assert_allclose(m.dsqrt_gxx(y), -2.0 / 8.0 * np.exp(-y / 8.0), rtol=1e-15)
    assert m.todict() == {"kind": "edge", "s": 3.0, "ell": 8.0} and m.sqrt_gxx(0.0) == 3.0
    for bad, words in [({"s": 0.0, "ell": 8.0}, "s must be a positive number, got 0.0"),
                       ({"s": 2.0, "ell": float("inf")}, "ell must be a positive number"),
                       ({"s": 2.0}, "ell")]:
        with pytest.raises(InputError, match=words):
            M.from_dict({"kind": "edge", **bad})


def test_table_from_file(tmp_path):
    f = tmp_path / "g.csv"
    f.write_text("# y, sqrt_gxx\n0, 1.0\n1, 0.9\n2, 0.85\n3, 0.82\n")
    t = M.from_dict({"kind": "table", "file": str(f)})
    assert t.sqrt_gxx(np.array([1.0]))[0] == pytest.approx(0.9)
    bad = tmp_path / "bad.csv"
    bad.write_text("0 1 2\n1 2 3\n")
    with pytest.raises(InputError, match="3 columns"):
        M.Table.from_file(str(bad))
    with pytest.raises(InputError, match="cannot read"):
        M.Table.from_file(str(tmp_path / "missing.csv"))


@pytest.mark.parametrize("m", [M.Linear(1.3, 40.0), M.Exponentials([(0.7, 12), (0.3, 36)], 0.1),
                               M.EdgeStretch(2.5, 8.0), M.Inverse(0.25),
                               M.Table([0, 1, 2], [1, 0.9, 0.8]),
                               M.parse("1 + 0.1*sin(2*pi*x/50)*y"),
                               M.Tensor("1 + y*y/100", "0.1*cos(x)", "1.2")])
def test_todict_round_trip(m):
    m2 = M.from_dict(m.todict())
    x, y = np.linspace(0, 5, 7), np.linspace(0, 1.5, 7)
    for a, b in zip(m.tensor(x, y), m2.tensor(x, y), strict=True):
        np.testing.assert_array_equal(np.broadcast_to(a, x.shape), np.broadcast_to(b, x.shape))


@pytest.mark.parametrize(
    "text, match",
    [
        ("__import__('os').system('echo hi')", "unknown function|not allowed"),
        ("y.real", "Attribute is not allowed"),
        ("foo + y", "unknown name 'foo'.*allowed names are .*exp"),
        ("exp(y, 2)", "exactly one argument"),
        ("[1, 2]", "List is not allowed"),
        ("lambda: 1", "Lambda is not allowed"),
        ("1 +", "cannot parse"),
        ("'a'", "only numbers"),
        ("y" + "+y" * 2000, "characters long"),
    ],
)
def test_parser_refuses_unsafe_or_malformed(text, match):
    with pytest.raises(InputError, match=match):
        M.parse(text)


def test_parser_arithmetic():
    f = M.compile_expression("-2**2 + sqrt(4)*x - tanh(0) + log(e) + cos(pi) + abs(-y)/2")
    assert f(np.array(3.0), np.array(4.0)) == pytest.approx(-4 + 6 - 0 + 1 - 1 + 2)


@pytest.mark.parametrize(
    "m, match",
    [
        (M.Linear(1.0, 5.0), r"√g_xx = -1 at material row y = 10"),
        (M.parse("sqrt(5 - y)"), r"nan at material row y = 10"),
        (M.parse("1 - y/5"), r"is -1 at material row y = 10"),
        (M.Tensor("1", "2", "1"), "not positive definite at material row y = 0"),
    ],
)
def test_check_names_the_bad_row(m, match):
    y = np.array([0.0, 2.0, 10.0])
    with pytest.raises(InputError, match=match):
        m.check(np.zeros_like(y), y)


@pytest.mark.parametrize(
    "spec, match",
    [
        ({"kind": "spline"}, "unknown metric kind 'spline'"),
        ({"kind": []}, "unknown metric kind \\[\\]"),
        ({"kind": "linear", "sqrt_g0": 1, "radius": 3}, "unknown key.*radius.*allowed keys"),
        ({"kind": "linear", "sqrt_g0": -1}, "sqrt_g0 must be a positive"),
        ({"kind": "inverse", "k": "big"}, "k must be a number"),
        ({}, "needs either sqrt_gxx"),
        ({"kind": "exponentials", "terms": [[1, 0]]}, "non-zero"),
    ],
)
def test_from_dict_errors(spec, match):
    with pytest.raises(InputError, match=match):
        M.from_dict(spec)


def test_caret_is_explained_as_not_a_power():
    with pytest.raises(M.MetricError, match=r"use \*\* for powers"):
        M.parse("1 - y^2/20")


def test_a_bad_expression_gives_one_error_and_no_python_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(M.MetricError):
            M.parse("1if y else 2")


def test_the_metric_subpackage_keeps_the_module_names():
    """aseleaf.metric, split into a subpackage, gives its modules' own objects under the old
    names; the old module's private names resolve, with a DeprecationWarning, for one release."""
    from aseleaf.metric import expression, kinds, profile, registry

    assert M.Exponentials is kinds.Exponentials and M.Tensor is kinds.Tensor
    assert M.from_dict is registry.from_dict and M.parse is registry.parse
    assert M.y_profile is profile.y_profile
    assert M.compile_expression is expression.compile_expression
    assert issubclass(M.MetricError, InputError)
    with pytest.warns(DeprecationWarning, match="aseleaf.metric.registry.KINDS"):
        assert M._KINDS is registry.KINDS
    with pytest.raises(AttributeError):
        _ = M._no_such_name
