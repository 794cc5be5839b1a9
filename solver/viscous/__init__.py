"""Viscous closures of the integral boundary layer: e^N transition, lag-entrainment."""
