"""TrackingController: compiled polynomial evaluation, clipping and saturation counting."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from test_sim_support import lqr_certificate

from drake_codesign.control.coordinates import (
    controller_inputs,
    controller_variables,
)
from drake_codesign.control.modes import MODES
from drake_codesign.control.polynomial import SparsePolynomial
from drake_codesign.systems.tracking_controller import (
    CompiledPolynomials,
    TrackingController,
    scalar_controller_variables,
)


def test_compiled_polynomials_match_sparse_polynomial_evaluation():
    rng = np.random.default_rng(0)
    polynomials = [
        SparsePolynomial(rng.integers(0, 4, size=(m, 11)), rng.normal(size=m)) for m in (30, 1, 12)
    ]
    polynomials[1] = SparsePolynomial.zero(11)
    compiled = CompiledPolynomials(polynomials)
    for _ in range(20):
        z = rng.normal(size=11)
        np.testing.assert_allclose(compiled(z), [p(z) for p in polynomials], rtol=1e-12)


def make_controller(state8, reference, period=0.01):
    certificate = lqr_certificate()
    controller = TrackingController(certificate, period)
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    controller.GetInputPort("state8").FixValue(context, state8)
    controller.GetInputPort("reference").FixValue(context, reference)
    return certificate, controller, simulator


def test_command_is_the_clipped_certificate_controller():
    rng = np.random.default_rng(1)
    state8, reference = rng.uniform(-0.2, 0.2, 8), rng.uniform(-0.2, 0.2, 12)
    certificate, controller, simulator = make_controller(state8, reference)
    simulator.Initialize()
    expected = controller_inputs(
        certificate, state8, reference[0:3], reference[3:6], reference[6:9], reference[9:12]
    )
    assert np.all(expected > [0, -1, -1]) and np.all(expected < [9.81, 1, 1])
    context = simulator.get_context()
    np.testing.assert_allclose(controller.GetOutputPort("command").Eval(context), expected)
    simulator.AdvanceTo(0.05)
    assert controller.GetOutputPort("saturation_events").Eval(context)[0] == 0


def test_saturated_samples_are_clipped_and_counted():
    state8 = np.r_[10.0, -10.0, -10.0, np.zeros(5)]  # far below, left of and behind the reference
    certificate, controller, simulator = make_controller(state8, np.zeros(12))
    simulator.AdvanceTo(0.095)  # samples at 0, 0.01, ..., 0.09
    context = simulator.get_context()
    command = controller.GetOutputPort("command").Eval(context)
    raw = controller_inputs(certificate, state8, *np.zeros((4, 3)))
    np.testing.assert_allclose(command, np.clip(raw, [0, -1, -1], [9.81, 1, 1]))
    assert command[0] == 9.81 and abs(command[1]) == 1.0
    assert controller.GetOutputPort("saturation_events").Eval(context)[0] == 10


@pytest.mark.parametrize("mode", ["paper", "improved", "flat"])
def test_float_controller_variables_match_the_numpy_implementation(mode):
    certificate = dataclasses.replace(lqr_certificate(), mode=mode)
    rng = np.random.default_rng(2)
    for _ in range(50):
        state8, reference = rng.uniform(-1, 1, 8), rng.uniform(-3, 3, 12)
        expected = controller_variables(
            certificate, state8, reference[0:3], reference[3:6], reference[6:9], reference[9:12]
        )
        got = scalar_controller_variables(certificate, state8.tolist(), reference.tolist())
        assert len(got) == len(expected) == len(MODES[mode].variables)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
