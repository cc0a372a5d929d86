"""The B-mode image of a probe pose: scan geometry, tissue echo and speckle (sim/imaging/ultrasound.py)."""
