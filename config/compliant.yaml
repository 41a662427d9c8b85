# axis_drive_ros: the default machine with the ballscrew's axial spring under the slide
# (load.compliance.kind axial, its 96.5 Hz mode), in its linear configuration, so that
# `axis-sim sweep --config config/compliant.yaml` measures the resonance the linear model
# predicts (docs/compliance.md, "Seeing the resonance").  Every parameter not given here
# is the default machine's (config/axis.yaml).
# Linear: slideway friction, bearings and preload drag off, the encoder unquantised, the
# current, voltage and D/A limits out of reach (the bridge voltage is also the gain Kbr of
# eq. 3, so Kia is scaled to keep Kbr Kia = 37.5); analysis/linear.py, linear_overrides.
/**:
  ros__parameters:
    compliance:
      kind: axial
    slide:
      variable_friction: false
    bearings:
      enabled: false
    ballscrew:
      preload_drag: 0.0
      viscous_drag: 0.0
    encoder:
      quantised: false
    amplifier:
      current_limit: 1000.0
      bridge_voltage: 1000.0
      current_loop_scaling: 0.0375
    position_controller:
      dac_limit: 100.0
