#Calibration procedures(issue 10) : wrist current ratio and K_t, break - away sweeps, arm gravity
#scales, grasp endpoints, pedal key — measured through the device interfaces only.
openmaster_add_part(calibration DEPS openmaster::core openmaster::model openmaster::devices
                        openmaster::leader fmt::fmt)
