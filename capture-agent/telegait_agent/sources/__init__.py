"""Frame sources behind one interface (:class:`FrameSource`): the Kinect v2, a replay of a
recording, the simulator. ``open_source(spec)`` picks one from a short text."""

from telegait_agent.sources.base import FrameSource, open_source

__all__ = ["FrameSource", "open_source"]
