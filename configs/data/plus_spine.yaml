# PLUS's SpinePhantom freehand recording (../shared/data/plus, BSD-3): 21 tracked 820 x 616 frames, no masks
# (intensity only), with the NN_MEAN device-set config (ImageToProbe, clip rectangle).
kind: plus
path: ../shared/data/plus/SpinePhantomFreehand.igs.mha
plus_config: ../shared/data/plus/Config_VolumeReconstruction_SpinePhantom_NN_MEAN.xml
