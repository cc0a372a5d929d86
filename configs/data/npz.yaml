# A sweep saved with inrjax.data.sweeps.save_sweep: `data=npz data.path=FILE.npz`.
kind: npz
path: ???
holdout_every: 0
