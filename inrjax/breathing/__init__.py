"""Breathing compensation: exhale-phase frame selection and segmentation QC (paper Sec. II-B, II-C)."""

from inrjax.breathing.exhale_minima import BreathingPhaseError, NoExhaleMinimaError, exhale_minima
from inrjax.breathing.phase import button_mask, exhale_mask, phase_mask
from inrjax.breathing.qc import QCError, QCResult, clean_labels, segmentation_qc
from inrjax.breathing.state import breathing_state_mm

__all__ = [
    "BreathingPhaseError", "NoExhaleMinimaError", "breathing_state_mm", "button_mask", "exhale_mask", "exhale_minima",
    "phase_mask", "QCError", "QCResult", "clean_labels", "segmentation_qc",
]
