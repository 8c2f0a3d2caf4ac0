"""Pure physics and geometry: polygons, the vessel's dynamics and thrusters, the harbour, and the scene kernels
that measure vessels in a harbour. Imports nothing of asvdock above :mod:`asvdock.util`."""
