"""What a certificate's proof covers of a flight: the flown stack, or only a model of it.

A certificate proves its error set invariant for the model it names (``notes.soundness``):
the 8-state model (paper, improved, flat modes: attitude rates commanded directly, the
law in continuous time), the rigid body under the continuous-time rate law (flat-rate),
or the rigid body under the rate law sampled and held for at most
``assumptions.hold_period`` s (sampled-data flat-rate). The simulator samples every
controller (``model="full"``: the rotor-level stack with both digital loops at the control
period; ``model="ideal"``: the 8-state model under the certificate's law sampled at the
same period), so only the last kind, flown on the rotor-level stack within its hold, is a
proof about the flown stack (up to the simulator's integration error, which no
certificate bounds); for the others the flight is checked, not proven. The proof itself
is the file's claim (``notes.proof``): ``run`` does not re-derive it.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.modes import MODES

_PERIOD_TOLERANCE = 1e-9  # relative: a control period equal to the hold, to rounding


@dataclass(frozen=True)
class ProofScope:
    """A certificate's claim about one flight.

    Attributes:
        claim: one line naming the model the proof is for and what of the flight it leaves
            to the checks (the text ``run``'s summary prints, report.json
            ``certificate.claim``).
        covers_flight: True when the proof's model is the flown stack: a proof
            (``notes.proof``) for the rigid body under the rate law sampled and held for at
            most ``assumptions.hold_period`` s, flown on the rotor-level plant with a control
            period no longer than the hold (report.json
            ``certificate.proof_covers_flight``); False: checked, not proven.
    """

    claim: str
    covers_flight: bool


def proof_scope(
    certificate: Certificate, control_period: float, model: str = "full", wind_within: bool = True
) -> ProofScope:
    """The scope of ``certificate``'s proof for a flight sampled every ``control_period`` s
    on the ``model`` plant (``"full"``: rotor-level; ``"ideal"``: the 8-state model);
    ``wind_within``: the flight's wind stayed inside the certificate's assumption (the
    chain's wind link). A proof whose model is the flown stack does not cover a flight
    whose wind broke its assumption."""
    if not certificate.proof:
        return ProofScope("numerically checked, not a proof", False)
    sampled = f"flown sampled every {control_period:g} s, which is checked, not proven"
    if not MODES[certificate.mode].rigid_body:
        if model == "ideal":
            return ProofScope(f"proof for the 8-state model in continuous time; {sampled}", False)
        return ProofScope(
            "proof for the 8-state model; the rotor-level flight is checked, not proven", False
        )
    held = certificate.assumptions.hold_period
    if held is None or control_period > held * (1.0 + _PERIOD_TOLERANCE):
        return ProofScope(
            f"proof for the rigid body under the continuous-time rate law; {sampled}", False
        )
    claim = f"proof for the rigid body under the rate law sampled and held for <= {held:g} s"
    if model == "full" and not wind_within:
        return ProofScope(f"{claim}; the flight's wind broke its assumption: not covered", False)
    return ProofScope(claim, model == "full")
