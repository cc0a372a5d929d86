"""The robot: the iiwa 14 model, force and visual-servo control, the closed-loop rollout to a Sweep."""
