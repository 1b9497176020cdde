#!/usr/bin/env python3
"""Plots of the robot experiment (written with the experiment code)."""
