"""The shared foundation: sparse polynomials, the certificate format, the CLI's error handling."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drake_codesign.cli.main import main
from drake_codesign.control.certificate import Assumptions, Certificate, PlanFacts
from drake_codesign.control.polynomial import SparsePolynomial
from drake_codesign.errors import InputError


def _quadratic_certificate() -> Certificate:
    n = 8
    eye = np.eye(n, dtype=int) * 2
    V = SparsePolynomial(eye, np.linspace(1.0, 2.0, n))
    linear = np.eye(n, dtype=int)
    gains = SparsePolynomial(linear, -np.arange(1.0, n + 1))
    hover = SparsePolynomial(np.zeros((1, n), int), [4.905])
    return Certificate(
        mode="paper",
        variables=tuple(f"e{i}" for i in range(1, n + 1)),
        V=V,
        eta=1.0,
        controller={"thrust": hover, "u_x": gains, "u_y": gains},
        delta=1.0,
        delta_position=0.5,
        delta_velocity=0.7,
        delta_attitude=0.2,
        assumptions=Assumptions(0.75, 1.0, 5.0, (0.0, -1.0, -1.0), (9.81, 1.0, 1.0)),
        solver="test",
    )


def test_polynomial_matches_direct_evaluation():
    rng = np.random.default_rng(0)
    exponents = rng.integers(0, 4, size=(12, 5))
    coefficients = rng.normal(size=12)
    p = SparsePolynomial(exponents, coefficients)
    z = rng.normal(size=(7, 5))
    direct = np.array(
        [sum(c * np.prod(x**e) for e, c in zip(exponents, coefficients, strict=True)) for x in z]
    )
    np.testing.assert_allclose(p(z), direct, rtol=1e-12)
    step = 1e-6
    gradient = p.gradient(z[0])
    for j in range(5):
        dz = np.zeros(5)
        dz[j] = step
        assert gradient[j] == pytest.approx((p(z[0] + dz) - p(z[0] - dz)) / (2 * step), rel=1e-6)


def test_polynomial_round_trips_through_drake():
    from pydrake.symbolic import Variable

    variables = [Variable(f"x{i}") for i in range(3)]
    p = SparsePolynomial([[2, 0, 1], [0, 1, 0], [0, 0, 0]], [1.5, -2.0, 0.25])
    back = SparsePolynomial.from_drake(p.to_drake(variables), variables)
    z = np.array([0.3, -1.2, 2.0])
    assert back(z) == pytest.approx(p(z))


def test_certificate_round_trips_exactly(tmp_path):
    certificate = _quadratic_certificate()
    path = tmp_path / "c.json"
    certificate.save(path)
    loaded = Certificate.load(path)
    assert loaded.to_json() == certificate.to_json()
    assert json.loads(path.read_text())["format"] == "drake-codesign/certificate@1"


@pytest.mark.parametrize(
    ("edit", "where"),
    [
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.update(eta=-1.0), "eta"),
        (lambda d: d.update(delta=float("nan")), "delta"),
        (lambda d: d["V"][0][0].append(1), "V"),
        (lambda d: d["controller"].pop("u_x"), "controller"),
        (lambda d: d["assumptions"].update(input_lower=[0, 0]), "assumptions.input_lower"),
        (lambda d: d.update(surprise=1), "surprise"),
        # An exponent beyond int64 used to overflow (a traceback), not a one-line error.
        (lambda d: d["V"][0][0].__setitem__(0, 10**30), "V"),
        # A hold without its crackle bound (or the reverse) used to crash check_covers and
        # verify's claim line with a TypeError.
        (lambda d: d["assumptions"].update(hold_period=0.01), "assumptions.crackle"),
        (lambda d: d["assumptions"].update(crackle=280.0), "assumptions.hold_period"),
    ],
)
def test_broken_certificate_files_name_the_key(tmp_path, edit, where):
    data = _quadratic_certificate().to_json()
    edit(data)
    path = tmp_path / "c.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as raised:
        Certificate.load(path)
    assert raised.value.where.startswith(where)
    assert str(path) in str(raised.value)


def test_certificate_refuses_weaker_assumptions():
    from types import SimpleNamespace

    certificate = _quadratic_certificate()
    plan = PlanFacts()  # a plan the certificate's assumptions do not depend on
    certificate.check_covers(SimpleNamespace(velocity=0.75, acceleration=1.0, jerk=5.0), plan)
    with pytest.raises(InputError, match="acceleration"):
        certificate.check_covers(SimpleNamespace(velocity=0.5, acceleration=2.0, jerk=1.0), plan)
    with pytest.raises(InputError, match="wind"):
        certificate.check_covers(
            SimpleNamespace(velocity=0.5, acceleration=1.0, jerk=1.0), plan, wind=1
        )


@pytest.mark.parametrize(
    "argv",
    [[], ["bogus"], ["plan"], ["check", "--mission", "x"], ["plan", "m", "--delta", "abc"]],
)
def test_cli_usage_errors_are_one_line_exit_2(capsys, argv):
    """Issue 15.12: the usage line first, then exactly one error line, exit 2."""
    assert main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("usage: drake-codesign"), lines
    assert lines[-1].startswith("error: ")
    assert sum(line.startswith("error") for line in lines) == 1
    assert not any("Traceback" in line for line in lines)


def test_unreadable_certificate_is_one_line(tmp_path, capsys):
    path = tmp_path / "missing.json"
    assert main(["verify", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.json" in err


def test_non_utf8_certificate_is_one_line(tmp_path, capsys):
    path = tmp_path / "binary.json"
    path.write_bytes(b'{"format": "\xff\xfe"}')
    assert main(["verify", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "binary.json" in err and "UTF-8" in err


def test_saved_certificate_has_ordinary_permissions(tmp_path):
    import os

    path = tmp_path / "c.json"
    _quadratic_certificate().save(path)
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
