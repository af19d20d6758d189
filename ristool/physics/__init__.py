"""Large-scale terahertz propagation: spreading, molecular absorption, antenna and RIS gains, noise."""
