"""Procedural worlds for the twin: flat-bar layouts, girders, jump fixtures, bridge spans."""
