# axis_drive_ros: a three-axis machine (docs/axes.md).  /** holds what every axis shares:
# the run settings (one clock) and the default of every component, the single-axis
# config/axis.yaml's values unless given here; each /<axis>/** section holds what that
# axis has of its own.  `axis-sim run --machine config/xyz.yaml`.
/**:
  ros__parameters:
    run:
      duration: 0.6
/x_axis/**:
  ros__parameters: {}
/y_axis/**:
  ros__parameters:
    slide:
      mass: 200.0       # kg: the lighter table of the cross slide
/z_axis/**:
  ros__parameters:
    slide:
      mass: 150.0                # kg: the spindle head
      gravity: negative          # vertical: positive motion raises it (REP 103 z up)
      counterweight_mass: 100.0  # kg: offsets 100 kg of its weight (0: none)
