"""Before a certificate FILE is flown: re-check it unless it is a shipped one.

A certificate's proof is the file's claim (``notes.proof``); ``run`` and a campaign print it
(report.json ``certificate.claim``, ``proof_covers_flight``) without re-deriving it. For a
shipped certificate (the same content as one in ``drake_codesign/data``, each verified by
the test suite) and a certificate ``run --synthesize`` made (``synthesize_verified``), the
claim has passed ``verify``; a file given by path may have been edited after its synthesis
(a gain changed by hand), and was flown and reported as proven. :func:`refuse_refuted`
runs ``verify``'s checks on such a file first and refuses it when one fails. Passing them
does not make the claim a proof (sampling can refute, not prove: ``verify``'s docstring).
"""

from __future__ import annotations

import logging
import time

from drake_codesign.control.certificate import Certificate, shipped_certificates
from drake_codesign.errors import InputError

log = logging.getLogger(__name__)


def is_shipped(certificate: Certificate) -> bool:
    """Whether ``certificate`` has the content of a shipped certificate (file JSON equal)."""
    content = certificate.to_json()
    return any(
        Certificate.load(path).to_json() == content for path in shipped_certificates().values()
    )


def refuse_refuted(certificate: Certificate, source: str) -> None:
    """Runs ``verify``'s checks on a certificate that is not a shipped one.

    Args:
        certificate: the certificate about to be flown.  source: its file (error messages).

    Raises:
        InputError: (``source``, the first failed check's name) a check of
            :func:`~drake_codesign.control.verify.verify_certificate` failed: the file's claim
            is refuted (``drake-codesign verify FILE`` prints every check), or a check
            could not be evaluated on its numbers (e.g. a gain of 1e308): nothing vouches
            for the file then either.
    """
    if is_shipped(certificate):
        return
    from drake_codesign.control.verify import UNEVALUABLE, verify_certificate

    started = time.perf_counter()
    log.debug("%s is not a shipped certificate: re-checking it with verify", source)
    try:
        report = verify_certificate(certificate, source=source)
    except UNEVALUABLE as error:
        raise InputError(
            source,
            "",
            f"a verify check could not be evaluated on the certificate's numbers "
            f"({type(error).__name__}: {error}); drake-codesign verify {source} shows which",
        ) from None
    failed = [check for check in report.checks if not check.passed]
    if failed:
        raise InputError(
            source,
            "",
            f"verify refutes the certificate: FAIL {failed[0].name} (worst margin "
            f"{failed[0].worst_margin:.3g}; drake-codesign verify {source} shows every check)",
        )
    log.info(
        "%s: every verify check passed in %.1f s (the file's claim is not refuted; not a proof)",
        source,
        time.perf_counter() - started,
    )
