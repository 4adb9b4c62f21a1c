"""Robotis OP3 as data: model.json (made by dancebench.robots.vendor_import), README, LICENSE."""
