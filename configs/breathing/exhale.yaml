# Free breathing: frames within +-0.3 s of each exhale minimum of the probe's AP trajectory.
mode: exhale
half_window_s: 0.3
stride: 1
