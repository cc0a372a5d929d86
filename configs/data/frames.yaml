# A folder of tracked frames: images/ (or frames.npy/.nii.gz/.tif), poses.npy/.txt/.csv, optional
# masks and timestamps, and a probe YAML (geometry + pose convention; inrjax/data/frames/probe_file.py).
# e.g. data=frames data.path=../shared/data/ultranerf_synthetic_l2 data.probe=ultranerf_synthetic
kind: frames
path: ???
