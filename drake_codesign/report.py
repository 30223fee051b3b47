"""report.json: the fields of DESIGN.md, built from a :class:`CodesignResult`."""

from __future__ import annotations

import math
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from drake_codesign import __version__
from drake_codesign.pipeline import CodesignResult, is_sampled_data, sampled_only, yaw_rate_limit


def versions() -> dict[str, str]:
    """Versions of the libraries a result depends on."""

    def installed(package: str) -> str:
        try:
            return version(package)
        except PackageNotFoundError:
            return "unknown"

    return {"drake": installed("drake"), "numpy": installed("numpy"), "drake_codesign": __version__}


def _number(value: float) -> float | None:
    """``value``, or None when NaN (JSON has no NaN)."""
    return None if math.isnan(value) else value


def build_report(result: CodesignResult) -> dict[str, Any]:
    """The report.json object: DESIGN.md's fields first, then documented extensions."""
    certificate = result.certificate
    omega = yaw_rate_limit(certificate)  # flat-rate: the set assumes |w_z| <= Omega
    planning = result.plan.report_fields()
    scope = result.proof_scope
    report: dict[str, Any] = {
        "mission": result.mission.name,
        "delta": certificate.delta,
        "delta_position": certificate.delta_position,
        "epsilon": planning["epsilon"],
        "planned_robustness": planning["planned_robustness"],
        "planned_robustness_continuous": planning["planned_robustness_continuous"],
        "simulated_robustness": result.simulated_robustness,
        "max_tracking_error": {
            name: {
                "position": outcome.position_error,
                "velocity": outcome.velocity_error,
                "attitude": outcome.attitude_error,
            }
            for name, outcome in result.drones.items()
        },
        "satisfied": result.satisfied,
        "times_s": result.times_s,
        "solvers": {"planning": planning.get("solver", ""), "synthesis": certificate.solver},
        "versions": versions(),
        # Extensions (README, "report.json").
        "certificate": {
            "name": result.certificate_name,
            "mode": certificate.mode,
            "delta_velocity": certificate.delta_velocity,
            "delta_attitude": certificate.delta_attitude,
            "assumptions": certificate.to_json()["assumptions"],
            "proof": certificate.proof,
            "claim": scope.claim,
            "proof_covers_flight": scope.covers_flight,
        },
        "required_margin": result.margin,
        "simulated_robustness_sampled": result.simulated_robustness_sampled,
        "dense_sample_period": result.simulation.dense_trace.sample_period,
        "tracking_error_bound": {n: o.position_error_bound for n, o in result.drones.items()},
        "max_V_ratio": {  # null when not recorded (JSON has no NaN)
            n: None if math.isnan(o.max_V_ratio) else o.max_V_ratio
            for n, o in result.drones.items()
        },
        "error_bounds": {
            "position": certificate.delta_position,
            "velocity": certificate.delta_velocity,
            "attitude": certificate.delta_attitude,
            "V_ratio": 1.0,
            **({} if omega is None else {"yaw_rate": omega}),
            **({"sample_V_ratio": 1.0} if is_sampled_data(certificate) else {}),
        },
        **(
            {}
            if omega is None
            else {"max_yaw_rate": {n: _number(o.max_yaw_rate) for n, o in result.drones.items()}}
        ),
        # sampled-data: max_k c_k V_k at the flight computer's samples
        **(
            {
                "max_sample_V_ratio": {
                    n: _number(o.max_sample_V_ratio) for n, o in result.drones.items()
                }
            }
            if is_sampled_data(certificate)
            else {}
        ),
        "tracking_checks": result.tracking_checks,
        "checked_at_samples_only": list(sampled_only(certificate)),
        "wind": {
            "bound": result.wind,
            "max": result.wind_extremes.max,
            "assumed": certificate.assumptions.wind,
            "max_rate": result.wind_extremes.max_rate,
            "assumed_rate": certificate.assumptions.wind_rate,
            "within_assumption": result.wind_within_assumption,
        },
        "saturation_events": {n: o.saturation_events for n, o in result.drones.items()},
        "mixer_clamps": {n: o.mixer_clamps for n, o in result.drones.items()},
        "chain": {
            "wind_within_assumption": result.wind_within_assumption,
            "planned_margin_met": result.planned_margin_met,
            "tracking_within_bound": result.tracking_within_bound,
            "inputs_within_bounds": result.inputs_within_bounds,
            "rotors_within_limits": result.rotors_within_limits,
            "satisfied": result.satisfied,
            "links": {link.label: link.status for link in result.chain_links},
            "holds": result.chain_holds,
        },
        "planning": planning,
    }
    return report
