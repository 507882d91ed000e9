"""The README's Python example as a program: freespace of a bundled ORFD frame with the geometric
baseline on the default device, its mask and overlay written as `offnet infer` writes them.
Fully typed: `python3 -m mypy --strict` checks it against the package's stubs (CI does).

usage: python3 freespace_of_a_frame.py OUT_DIR
"""
import os
import sys

import numpy as np
import numpy.typing as npt

import offnet


def traversable_share(mask: npt.NDArray[np.uint8]) -> float:
    return float(np.count_nonzero(mask)) / mask.size


def main(out_dir: str) -> None:
    seq = os.path.join(offnet.data_dir(), "orfd-examples", "y0613_1242")
    ts = "1623721491895"
    image = offnet.read_image(f"{seq}/image_data/{ts}.png")
    depth = offnet.read_depth(f"{seq}/dense_depth/{ts}.png", 256)
    calib = offnet.read_calib(f"{seq}/calib/{ts}.txt", format="orfd")
    fs = offnet.Freespace(model="geometric")
    mask, prob = fs.run(image, depth, calib)
    os.makedirs(out_dir, exist_ok=True)
    offnet.write_mask(os.path.join(out_dir, f"{ts}_mask.png"), mask)
    offnet.write_overlay(os.path.join(out_dir, f"{ts}_overlay.png"), image, mask, offnet.normals(depth, calib))
    print(f"offnet {offnet.__version__}: {traversable_share(mask):.1%} traversable, mean probability "
          f"{float(prob.mean()):.3f} ({fs.device})")


if __name__ == "__main__":
    main(sys.argv[1])
