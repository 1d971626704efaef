# Overlay of config/detector.yaml for launch/demo.launch (detector:=cnn): the package's own person CenterNet
# (the yaml's defaults: mobilenetv2, models/centernet_mobilenetv2_person.pth) on the simulator's 640 x 480
# renders, front and back camera in one batch.
labels: [person]
# The re-ID CNN (models/reid_mot.pt) gives the tracker its appearance embeddings.
embedder: cnn
embedder_weights: models/reid_mot.pt
