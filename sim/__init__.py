"""Simulation: robot, world, env, sensors. MuJoCo picks its OpenGL platform when first imported, so a headless
machine gets EGL here, before any module of the package imports it (rendering only; physics needs no GL)."""

from sim.render import use_headless_gl

use_headless_gl()
