"""Exteroceptive sensors on one static Embree scene of the world.

raycast (RayCaster) · depth (DepthCameras; the mounts are the robot spec's) · noise (DepthNoiseConfig, DepthNoiseModel,
process_real) · perlin (PerlinField, for the hole step) · stream (DepthStream: 15 Hz, per-camera delay) ·
scan (LidarScan) · elevation (grid_points, sample_elevation). Import the module you need: this package imports
nothing itself, so an expert that only samples elevation maps never loads Embree or OpenCV.
"""
