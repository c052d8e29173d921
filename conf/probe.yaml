# Linear probes of the vision encoder's frozen features on a condition's train and val frames
# (tools/probe_vision.py, mmlang/metrics/probe.py): screens read-outs before any training.
#   python tools/probe_vision.py model.encoders.vision.backbone.input_scale=2
#   python tools/probe_vision.py model/encoders/vision=resnet18 data=v1_c6_o9_notx_a4
defaults:
  - train
  - _self_

experiment_name: probe
probe:
  every: 4                # every 4th frame of each train episode fits the probe; every val frame scores it
  slots: [object, colour]
