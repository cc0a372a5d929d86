# @package _global_
# Free breathing: the robot sweeps continuously while the volunteer breathes; the breathing
# filter (breathing=exhale by default) keeps the frames around each exhale minimum.
volunteer:
  breathing:
    mode: free
