# Overlay for the paper's satellite config (escvs-tune config/satellite.yaml THIS_FILE): the
# channels law, one estimate and one dither frequency per wheel, with every gain left at the
# paper's Table 1 values. Entry i (body axis) and entry i+3 (wheel i) come from the same wheel
# torque, so they share channel i; the ratios are those of config/satellite_channels.yaml.
escvs_controller:
  ros__parameters:
    channels: [0, 1, 2, 0, 1, 2]
    channel_ratios: [1.0, 1.21, 1.4641]
