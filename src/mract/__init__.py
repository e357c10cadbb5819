"""mract: magneto-rheological clutch actuators, from physics to verified controllers."""

__version__ = "0.1.0"
