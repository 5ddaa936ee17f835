"""Sub-commands of the ``uavplan`` CLI, one module each (found automatically)."""
