"""offnet-vk from Python: off-road freespace detection (OFF-Net, SNE-RoadSeg, FuseNet, a geometric
baseline) on a Vulkan device or the CPU reference, numpy in and out.

    import offnet
    fs = offnet.Freespace()                      # geometric baseline, default device
    mask, prob = fs.run(image, depth, calib)     # image H x W x 3 uint8, depth H x W float32 metres

Everything runs in liboffnet.so (the C++ engine the `offnet` tool uses): the results are the
tool's, bit for bit. Errors are offnet.Error (a RuntimeError) with the tool's messages; a bad
argument is offnet.InvalidArgument (also a ValueError). The GIL is released while a call works.

device= (everywhere): None or "default" = the default device, the one `offnet` uses without
--device (first discrete GPU, else integrated, else lavapipe); "cpu" = the CPU reference; an index
or a name substring of offnet.devices().
"""

import atexit as _atexit
import os as _os

from ._offnet import (
    __version__,
    Calib,
    DeviceLost,
    DeviceNotFound,
    Error,
    Freespace,
    InvalidArgument,
    Model,
    ModelInfo,
    OutOfDeviceMemory,
    WriteError,
    complete_depth,
    devices,
    known_architectures,
    load,
    normals,
    project_lidar,
    random_model,
    read_calib,
    read_depth,
    read_image,
    read_lidar,
    release_devices,
    write_mask,
    write_overlay,
)
from ._paths import DATA_DIR as _DATA_DIR

__all__ = [
    "__version__", "Calib", "DeviceLost", "DeviceNotFound", "Error", "Freespace", "InvalidArgument", "Model", "ModelInfo",
    "OutOfDeviceMemory", "WriteError", "complete_depth", "data_dir", "devices", "known_architectures", "load",
    "normals", "project_lidar", "random_model", "read_calib", "read_depth", "read_image", "read_lidar",
    "release_devices", "write_mask", "write_overlay",
]


def data_dir() -> str:
    """The folder of the bundled frames (orfd-examples/, kitti-object/, kitti-road-sne/): the
    source tree's data/ for the build tree, <prefix>/share/offnet/data when installed."""
    return _os.path.normpath(_os.path.join(_os.path.dirname(_os.path.abspath(__file__)), _DATA_DIR))


# Devices are closed while the interpreter is still whole, not during its teardown.
_atexit.register(release_devices)
