"""Importing SAPIEN quietly, and the CPU physics system every scene here runs on.

SAPIEN warns at import when the system has no ``libvulkan``; on a machine without a Vulkan
device that is the normal case (no rendering), so the warning is filtered here, once.
"""

from __future__ import annotations

import warnings

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=".*libvulkan.*")
    import sapien  # noqa: F401  (re-exported)


def cpu_scene(timestep: float = 1 / 250) -> sapien.Scene:
    """A scene with CPU physics and no renderer (``sapien.Scene()`` needs a Vulkan device)."""
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.set_timestep(timestep)
    return scene


__all__ = ["cpu_scene", "sapien"]
