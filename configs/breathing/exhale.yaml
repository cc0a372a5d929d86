# Free breathing: frames within +-0.4 s (breathing.half_window_s, the default) of each exhale
# minimum of the probe's AP trajectory.
mode: exhale
