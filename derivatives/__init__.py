"""Trim of the hover reference and stability/control derivatives by perturbing a backend."""

from .estimator import (DEFAULT_STEP, NAMES, RESOLUTION_STUDY_WARNING, Derivatives, ResolutionStudyWarning,
                        StepStudyWarning, estimate_derivatives, perturbation_states)
from .scales import ReferenceScales
from .trim import TrimResult, control_effectiveness, trim

__all__ = ["DEFAULT_STEP", "NAMES", "RESOLUTION_STUDY_WARNING", "Derivatives", "ResolutionStudyWarning",
           "StepStudyWarning", "estimate_derivatives",
           "perturbation_states", "ReferenceScales", "TrimResult", "control_effectiveness", "trim"]
