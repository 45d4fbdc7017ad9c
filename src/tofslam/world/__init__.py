"""Worlds to fly in: building descriptions, the built-in thesis buildings, mesh import, ray casting.

Public API (see docs/dev/INTERFACES.md): :func:`load_world`, :func:`list_builtin_worlds`,
:class:`World`, :class:`Floor`, :class:`RayCaster`.
"""

from tofslam.world.compile import Floor
from tofslam.world.raycast import RayCaster
from tofslam.world.world import World, list_builtin_worlds, load_world

__all__ = ["Floor", "RayCaster", "World", "list_builtin_worlds", "load_world"]
