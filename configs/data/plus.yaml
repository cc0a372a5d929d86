# A PLUS toolkit sequence (.igs.mha / .seq.mha / .seq.nrrd) with its device-set config XML
# (ImageToProbe). PLUS files carry no segmentation: the INR then fits intensity only.
# e.g. data=plus data.path=../shared/data/plus/SpinePhantomFreehand.igs.mha
#      data.plus_config=../shared/data/plus/Config_VolumeReconstruction_SpinePhantom_NN_MEAN.xml
kind: plus
path: ???
