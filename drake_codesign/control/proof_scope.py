"""What a certificate's proof covers of a flight: the flown stack, or only a model of it.

A certificate proves its error set invariant for the model it names (``notes.soundness``):
the 8-state model (paper, improved, flat modes: attitude rates commanded directly, the
law in continuous time), the rigid body under the continuous-time rate law (flat-rate),
or the rigid body under the rate law sampled and held for at most
``assumptions.hold_period`` s (sampled-data flat-rate). ``run`` flies the rotor-level
stack with both digital loops sampled at the control period, so only the last kind is a
proof about the flown stack (up to the simulator's integration error, which no
certificate bounds); for the others the flight is checked, not proven.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake_codesign.control.certificate import Certificate
from drake_codesign.control.modes import MODES


@dataclass(frozen=True)
class ProofScope:
    """A certificate's claim about one flight.

    Attributes:
        claim: one line naming the model the proof is for and what of the flight it leaves
            to the checks (the text ``run``'s summary prints).
        covers_flight: True when the proof's model is the flown stack: a proof
            (``notes.proof``) for the rigid body under the rate law sampled and held for at
            most ``assumptions.hold_period`` s, flown on the rotor-level plant (``run``
            refuses a control period longer than the hold); False: checked, not proven.
    """

    claim: str
    covers_flight: bool


def proof_scope(certificate: Certificate, control_period: float, model: str = "full") -> ProofScope:
    """The scope of ``certificate``'s proof for a flight sampled every ``control_period`` s
    on the ``model`` plant (``"full"``: rotor-level; ``"ideal"``: the 8-state model)."""
    rigid_body = MODES[certificate.mode].rigid_body
    held = certificate.assumptions.hold_period
    if not certificate.proof:
        return ProofScope("numerically checked, not a proof", False)
    if not rigid_body:
        return ProofScope("proof for the 8-state model", False)
    if held is None:
        return ProofScope(
            "proof for the rigid body under the continuous-time rate law; flown sampled "
            f"every {control_period:g} s, which is checked, not proven",
            False,
        )
    return ProofScope(
        f"proof for the rigid body under the rate law sampled and held for <= {held:g} s",
        model == "full",
    )
