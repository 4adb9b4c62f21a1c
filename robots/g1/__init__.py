"""Unitree G1, 29 dof, as data: model.json (made by dancebench.robots.vendor_import), README."""
