"""Breathing compensation: exhale-phase frame selection and segmentation QC (paper Sec. II-B, II-C)."""

from inrjax.breathing.phase import (
    BreathingPhaseError,
    NoExhaleMinimaError,
    breathing_state_mm,
    button_mask,
    exhale_mask,
    exhale_minima,
    phase_mask,
)
from inrjax.breathing.qc import QCError, QCResult, clean_labels, segmentation_qc

__all__ = [
    "BreathingPhaseError", "NoExhaleMinimaError", "breathing_state_mm", "button_mask", "exhale_mask", "exhale_minima",
    "phase_mask", "QCError", "QCResult", "clean_labels", "segmentation_qc",
]
