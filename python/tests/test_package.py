"""The package itself: devices() lists lavapipe, data_dir() holds the bundled frames, the README
example runs, and `cmake --install` gives a package that imports from the prefix with its RPATH
reaching the installed liboffnet.so and its data under share/offnet/data."""

import os
import re
import subprocess
import sys

import offnet

HERE = os.path.dirname(os.path.abspath(__file__))


def test_devices_list_lavapipe():
    found = offnet.devices()
    lavapipe = [d for d in found if "llvmpipe" in d["name"]]
    assert lavapipe, found
    d = lavapipe[0]
    assert d["type"] == "cpu" and d["index"] == found.index(d) and d["max_storage_buffer_range"] > 0
    # The portability report's device facts are here too (DeviceInfo).
    assert d["driver_name"] == "llvmpipe" and d["driver_version"] and d["max_texel_buffer_elements"] > 0
    assert d["int64"] is True  # lavapipe has shaderInt64: the paired-store kernels run
    assert isinstance(d["timestamps"], bool) and isinstance(d["vendor_id"], int) and d["subgroup_size"] in (4, 8, 16)


def test_validation_layers_on(orfd_arrays):
    """OFFNET_VALIDATE=1 (conftest.py): the layer is loaded once a device opens, so a message
    fails the call that caused it (offnet.Error), or the test after which a device closed."""
    _, image, depth, calib = orfd_arrays[0]
    offnet.Freespace(device="default").run(image, depth, calib)
    assert any("VkLayer_khronos_validation" in line for line in open("/proc/self/maps"))


def test_version_is_the_tools(cli):
    # `offnet --version` prints "offnet X.Y.Z (git ...)"; the package says the same X.Y.Z.
    assert cli("--version").split()[1] == offnet.__version__
    assert offnet.__version__.count(".") == 2


def test_data_dir():
    for sub in ("orfd-examples", "kitti-object", "kitti-road-sne"):
        assert os.path.isdir(os.path.join(offnet.data_dir(), sub)), sub


def test_readme_example(capsys):
    text = open(os.path.join(HERE, "..", "..", "README.md")).read()
    section = text[text.index("\n## Python\n"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, "README.md (Python)", "exec"), {})
    assert "of the image is traversable (CPU reference)" in capsys.readouterr().out


def test_install(scratch):
    build = os.path.normpath(os.path.join(os.path.dirname(offnet.__file__), "..", ".."))
    assert os.path.exists(os.path.join(build, "CMakeCache.txt")), f"{build} is not the build tree"
    prefix = os.path.join(scratch, "install-prefix")
    subprocess.run(["cmake", "--install", build, "--prefix", prefix], check=True, capture_output=True)
    site = os.path.join(prefix, "lib", f"python{sys.version_info[0]}.{sys.version_info[1]}", "site-packages")
    probe = ("import offnet, sys; print(offnet.__file__); print(offnet.data_dir()); "
             "print([l.split()[-1] for l in open('/proc/self/maps') if 'liboffnet.so' in l][0])")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_LIBRARY_PATH")}
    env["PYTHONPATH"] = site
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True, env=env,
                         cwd=scratch).stdout.split("\n")
    real = os.path.realpath
    assert real(out[0]) == real(os.path.join(site, "offnet", "__init__.py"))
    assert real(out[1]) == real(os.path.join(prefix, "share", "offnet", "data"))
    assert os.path.isdir(os.path.join(out[1], "orfd-examples"))
    assert real(out[2]).startswith(real(prefix) + os.sep), f"loaded {out[2]}, not the installed library"
