"""Verification layer: gain conditions of the paper's propositions and Lyapunov certificates.

``conditions`` evaluates Props. 1-3 as printed beside their corrected forms; ``lmi`` builds
LMI certificates (cvxpy, imported lazily inside its functions) that are re-checked with
numpy before they count; ``results`` holds the frozen records both return.
"""

from __future__ import annotations

from .conditions import ProofConstants, check_conditions, derive_constants
from .results import STATUSES, Certificate, CheckResult

__all__ = [
    "STATUSES",
    "Certificate",
    "CheckResult",
    "ProofConstants",
    "check_conditions",
    "derive_constants",
]
