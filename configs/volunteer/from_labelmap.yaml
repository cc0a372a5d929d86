# A volunteer from a patient's CT label map (NIfTI, any orientation and spacing: its affine
# places it), scanned by the simulated robot like a parametric one:
#   python -m inrjax volunteer=from_labelmap volunteer.path=seg.nii.gz
#   python -m inrjax.app.sim volunteer=from_labelmap volunteer.path=seg.nii.gz 'volunteer.labels={aorta: 1, body: 2}'
# sim/anatomy/labelmap_load.py builds it: the aorta's sdf (sub-voxel, smooth) and mesh from its
# label, the skin from the body outline (or a dome fitted over the labels when the map has
# no body label), the sweep starting over the aorta's cranial end. Loading takes seconds.
# Ids below are TotalSegmentator v2 `total` ids; a table on the command line is merged
# into this one (set a class to [] to drop its defaults).
kind: labelmap
name: labelmap
seed: 0
path: null
labels:              # tissue class -> label id(s) ("a-b": a range); unlisted ids are soft tissue
  aorta: 52          # required: becomes the signed distance, the mesh and the diameter
  body: []           # body outline, soft tissue (TotalSegmentator task `body`: its ids here)
  ivc: [63, "64-68"] # dark vessels: IVC, portal/splenic vein, iliac arteries and veins
  bone: ["25-50", "69-78", "91-116"]  # sacrum, vertebrae, limbs, hips, skull, ribs, sternum
  disc: [117]        # costal cartilages
  muscle: ["80-89"]  # gluteus, autochthon, iliopsoas
  gas: ["10-14", 16] # lungs, trachea
  fat: []
  skin: []
  viscera: []
sdf_spacing_mm: 0.5  # fine grid of the aorta's signed distance
margin_mm: 10.0      # outside kept around the aorta in that grid
smooth_mm: null      # blur of the aorta mask (null: the map's largest voxel spacing)
fitted_wall_mm: 25.0 # without a body label: fitted skin this far above the labels
min_diameter_mm: 8.0 # smaller aortas are refused (too small to scan)
min_length_mm: 30.0
breathing:           # sim.breathing.BreathingConfig, as in v1.yaml
  period_s: 4.0
  amplitude_mm: 8.0
  n_exp: 2.0
  ap_fraction: 0.6
  cc_per_ap: 0.8
