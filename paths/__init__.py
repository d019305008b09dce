"""Paths to follow: C^3 splines with closest-point projection and the named tracks.

Empty until the paths issue lands; nothing here is presented as working.
"""
