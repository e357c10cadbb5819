"""FMI 2.0 co-simulation export of an actuator (`mract fmu`); see docs/fmu.md."""
