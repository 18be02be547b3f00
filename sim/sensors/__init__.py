"""Exteroceptive sensors on one static scene of the world: Embree on the host, Warp's BVH where the physics runs.

raycast (RayCaster) · depth (DepthCameras; the mounts are the robot spec's) · noise (DepthNoiseConfig, DepthNoiseModel,
process_real) · perlin (PerlinField, for the hole step) · stream (DepthStream: 15 Hz, per-camera delay) ·
scan (LidarScan) · elevation (grid_points, sample_elevation). On a GPU: warp_raycast (WarpRayCaster) · stream_torch
(DeviceDepthStream) · noise_torch (DeviceDepthNoise) · perlin_torch. Import the module you need: this package imports
nothing itself, so an expert that only samples elevation maps never loads Embree or OpenCV.
"""
