"""The errors that say an optional part is missing: an SDK or model package not installed,
or a device that does not answer.

Both are something the user fixes (install the extra, plug the camera in, put the robot in
sport mode), not a bug, so the CLI prints them as one line rather than a traceback; their
messages say what to do. They stay the built-in types they refine (ImportError,
RuntimeError) for code that catches those.
"""

from __future__ import annotations


class MissingExtraError(ImportError):
    """An optional package (pyk4a, unitree_sdk2py, transformers, mobile_sam) is not
    installed; the message names the extra or script that installs it."""


class DeviceUnavailableError(RuntimeError):
    """A device the run needs does not answer: no Azure Kinect on USB, no Go2 odometry on
    the network."""
