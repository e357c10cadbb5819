"""Physics models of an MR clutch actuator. SI units throughout."""
