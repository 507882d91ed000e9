"""The package itself: devices() lists lavapipe, data_dir() holds the bundled frames, the README
example runs, `cmake --install` gives a package that imports from the prefix with its RPATH
reaching the installed liboffnet.so and its data under share/offnet/data, `pip install
--no-build-isolation .` installs a working package into a virtual environment, the wheel holds
the module, the library and the data, and the stubs type-check an example under mypy --strict."""

import ast
import os
import re
import subprocess
import sys
import zipfile

import offnet

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.normpath(os.path.join(HERE, "..", ".."))
BUILD = os.path.normpath(os.path.join(os.path.dirname(offnet.__file__), "..", ".."))
EXAMPLE = os.path.join(SOURCE, "python", "examples", "freespace_of_a_frame.py")
# A probe run in a fresh interpreter: where the package, its data and its library came from, and
# a frame on the default device.
PROBE = ("import offnet, numpy as np; print(offnet.__file__); print(offnet.data_dir()); "
         "print([l.split()[-1] for l in open('/proc/self/maps') if 'liboffnet.so' in l][0]); "
         "fs = offnet.Freespace(model='geometric', size=(320, 192)); "
         "print(fs.device, offnet.__version__)")


def clean_env(**extra):
    """The environment without the build tree's package or library on a path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_LIBRARY_PATH")}
    env.update(extra)
    return env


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


def test_readme_is_a_guide():
    """At most 250 lines in the order a newcomer needs, figures dated, never by work period."""
    lines = open(os.path.join(SOURCE, "README.md")).read().split("\n")
    assert len(lines) <= 251, f"README.md has {len(lines)} lines"
    headings = [line for line in lines if line.startswith("## ")]
    assert headings[:3] == ["## Quick start", "## Your own data", "## Models and their published weights"]
    assert not [line for line in lines if re.search(r"\bsession \d", line, re.I)]


def test_readme_example(capsys):
    text = open(os.path.join(HERE, "..", "..", "README.md")).read()
    section = text[text.index("\n## Python\n"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, "README.md (Python)", "exec"), {})
    # device left out: the default device, as the tool's (lavapipe here), not the CPU reference.
    assert re.search(r"of the image is traversable \(llvmpipe", capsys.readouterr().out)


def test_install(scratch):
    build = BUILD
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


def test_pip_install_into_a_virtual_environment(scratch):
    """pip install --no-build-isolation . as the README says it (offline: Debian's pip and
    setuptools; CMake builds the library and the module in build-pip/, about 2 minutes on 2 cores
    the first time). The package imports in a fresh interpreter away from the checkout, with the
    library and the data it carries."""
    venv = os.path.join(scratch, "venv")
    subprocess.run([sys.executable, "-m", "venv", "--clear", "--system-site-packages", "--without-pip", venv],
                   check=True)
    python = os.path.join(venv, "bin", "python")
    done = subprocess.run([python, "-m", "pip", "install", "--no-build-isolation", "--no-deps", "--no-index",
                           "--disable-pip-version-check", SOURCE], capture_output=True, text=True,
                          env={k: v for k, v in clean_env().items() if k != "OFFNET_BUILD_DIR"})
    assert done.returncode == 0, done.stdout + done.stderr
    site = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    out = subprocess.run([python, "-c", PROBE], check=True, capture_output=True, text=True, env=clean_env(),
                         cwd=scratch).stdout.split("\n")
    real = os.path.realpath
    package = os.path.join(site, "offnet")
    assert real(out[0]) == real(os.path.join(package, "__init__.py"))
    assert real(out[1]) == real(os.path.join(package, "data")) and os.path.isdir(os.path.join(out[1], "orfd-examples"))
    assert real(out[2]) == real(os.path.join(package, "liboffnet.so.0")), f"loaded {out[2]}"
    assert out[3].startswith("llvmpipe") and out[3].endswith(" " + offnet.__version__), out[3]
    done = subprocess.run([python, "-m", "pip", "uninstall", "-y", "offnet"], capture_output=True, text=True)
    assert done.returncode == 0 and not os.path.exists(package), done.stdout + done.stderr


def test_wheel_holds_module_library_stubs_and_data(scratch):
    """python3 -m build --no-isolation --wheel: a platform wheel of the package as installed."""
    out = os.path.join(scratch, "wheelhouse")
    done = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--wheel", "--outdir", out, SOURCE],
                          capture_output=True, text=True, env=clean_env(OFFNET_BUILD_DIR=BUILD))
    assert done.returncode == 0, done.stdout + done.stderr
    wheel = os.path.join(out, f"offnet-{offnet.__version__}-cp{sys.version_info[0]}{sys.version_info[1]}-"
                         f"cp{sys.version_info[0]}{sys.version_info[1]}-linux_x86_64.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for want in ("offnet/__init__.py", "offnet/_offnet.pyi", "offnet/py.typed", "offnet/_paths.py",
                 "offnet/liboffnet.so.0", "offnet/data/orfd-examples/y0613_1242/calib/1623721491895.txt"):
        assert want in names, want
    assert any(re.fullmatch(r"offnet/_offnet\.cpython-.*\.so", n) for n in names)
    # One copy of the library, under the name the module asks for.
    assert [n for n in names if "liboffnet.so" in n] == ["offnet/liboffnet.so.0"]
    metadata = zipfile.ZipFile(wheel).read(f"offnet-{offnet.__version__}.dist-info/METADATA").decode()
    assert f"Version: {offnet.__version__}" in metadata and "Requires-Dist: numpy" in metadata


def stub_names():
    tree = ast.parse(open(os.path.join(SOURCE, "python", "offnet", "_offnet.pyi")).read())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def test_stubs_cover_the_module_and_type_check_an_example(scratch):
    public = {n for n in dir(offnet._offnet) if not n.startswith("__") or n == "__version__"}
    assert public - stub_names() == set(), "names of offnet._offnet without a stub"
    # The stubs of each class list its public members.
    tree = ast.parse(open(os.path.join(SOURCE, "python", "offnet", "_offnet.pyi")).read())
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and hasattr(offnet._offnet, node.name):
            members = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
            actual = {n for n in vars(getattr(offnet._offnet, node.name)) if not n.startswith("_")}
            assert actual - members == set(), f"{node.name}: members without a stub"
    # mypy --strict on the example, against the built package and its stubs; a wrong type fails.
    env = clean_env(MYPYPATH=os.path.dirname(os.path.dirname(offnet.__file__)))
    mypy = [sys.executable, "-m", "mypy", "--strict", "--no-incremental", "--cache-dir", os.devnull]
    done = subprocess.run([*mypy, EXAMPLE], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    wrong = os.path.join(scratch, "wrongly_typed.py")
    open(wrong, "w").write("import offnet\nmask: int = offnet.read_image('a.png')\n")
    done = subprocess.run([*mypy, wrong], capture_output=True, text=True, env=env)
    assert done.returncode == 1 and "Incompatible types in assignment" in done.stdout, done.stdout
    # And the example runs: the mask and overlay as infer writes them.
    out = os.path.join(scratch, "example_out")
    done = subprocess.run([sys.executable, EXAMPLE, out], capture_output=True, text=True)
    assert done.returncode == 0 and "% traversable" in done.stdout, done.stdout + done.stderr
    assert sorted(os.listdir(out)) == ["1623721491895_mask.png", "1623721491895_overlay.png"]
