# Overlay for the paper's quadcopter config (escvs-tune config/quad.yaml THIS_FILE): the channels
# law, one estimate and one dither frequency per body axis, with every gain left at the paper's
# Table 2 values; the ratios are those of docs/tuning/quad_channels.yaml.
escvs_controller:
  ros__parameters:
    channels: [0, 1, 2]
    channel_ratios: [1.0, 1.18, 1.73]
