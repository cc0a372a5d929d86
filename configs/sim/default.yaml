# Robot side of the simulated sweep (sim/robot/rollout.py RolloutConfig.from_dict keys).
# Run: sim.robot.rollout.rollout_sweep(RolloutConfig.from_dict(<this>), vol, breath, key); timing:
# bench/sim_rollout.py. On the shared 2-core CPU (2026-12-14) the frame step compiles in
# ~32 s and this sweep (128 px images, host frame loop) runs at 2.8 simulated s per wall s.
# Reaches (v1, free breathing): force 5 +- 1 N in >= 95 % of frames, aorta centred within
# 5 mm in >= 90 % of frames, sweep from the hiatus to past the bifurcation.
n_frames: 600            # 60 s at 10 Hz; frames after the end condition are not kept
frame_rate_hz: 10.0      # ultrasound frames per second (50 physics substeps each)
timestep_s: 0.002        # MuJoCo step, s (sim=fast_physics: 4 ms, half the cost, another sweep; docs/bench-history.md)
solver_iterations: null  # MuJoCo constraint-solver iterations; null = the MJCF's 1
ls_iterations: null      # its line-search steps; null = the MJCF's 4
start_offset_mm: 0.0     # start at the aorta's cranial end (hiatus)
start_lateral_mm: 3.0    # initial manual misplacement, mm (the servo removes it)
start_height_mm: 2.0     # initial gap above the skin, mm
contact_force_n: 1.0     # in contact above this force, N
impedance:
  force_n: 5.0           # paper: constant 5 N along the probe axis
  k_axis: 200.0          # paper: 200 N/m along the probe axis
  k_trans: 2000.0        # N/m lateral / longitudinal
  k_rot: 60.0            # N m / rad
  d_axis: 10.0           # N s / m
  d_trans: 120.0         # N s / m
  d_rot: 4.0             # N m s / rad
  axis_tau_s: 0.05       # axial set-point leak, s
  k_null: 8.0            # N m / rad
  d_null: 1.5            # N m s / rad
  null_reg: 0.001
servo:
  gain: 0.6              # fraction of the lateral error corrected per frame
  max_lateral_mm: 2.0    # per frame
  step_mm: 0.4           # per frame: 4 mm/s along the aorta
  gate_mm: 8.0           # outlier gate on the centroid track
  min_area_px: 8.0       # fewer pixels = no aorta
  stop_after: 10         # K frames without aorta end the sweep
  history: 5             # median over this many centroids
ultrasound:
  width_px: 128
  height_px: 128
  n_lines: 64
  n_samples: 256
  sdf_segments: 0        # 32: aorta sdf over the 32 segments nearest the image plane, ~1.7x faster frames, checked exact; 0: all (every table)
segmenter:
  kind: emulated         # emulated (failures as configured below) | learned (sim/segmenter/unet.py network)
  checkpoint: null       # learned: orbax checkpoint dir; null = the shipped sim/assets/segmenter_unet
  threshold: 0.5         # learned: aorta probability above which a pixel is aorta
  # emulated: failure rates per frame at rest (sim/segmenter/emulated.py)
  drop_rate: 0.02
  under_rate: 0.05
  over_rate: 0.05
  fp_rate: 0.02
  jitter_px: 0.5
