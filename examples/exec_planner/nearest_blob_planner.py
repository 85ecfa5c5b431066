#!/usr/bin/python3
"""An example external planner for `pickbench --planner exec:COMMAND` (protocol
pickbench-planner/1, pipeline/perception/README.md "External planners").

It reads one JSON request per line on stdin and writes one JSON reply per line on stdout. The
method is deliberately small: the connected region of coloured (saturated) pixels around the one
nearest the camera, approached along the camera's view direction, closed across the
region's narrower horizontal extent. It does not look for the target by name (it has no
detector), so it suits single-object scenes; its point is to show the protocol, with Debian's
python3 and numpy only (the PNG files are decoded with zlib, no imaging library).

Run: pickbench pick scenarios/single_box.yaml --planner "exec:python3 examples/exec_planner/nearest_blob_planner.py"
"""
import json
import struct
import sys
import zlib

import numpy as np


def read_png(path):
    """8-bit RGB or 16-bit grey PNG (what pickbench writes) -> numpy array (H, W[, C])."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(path + ": not a PNG file")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    width, height, depth, colour, _, _, interlace = header
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour]
    if interlace != 0 or depth not in (8, 16):
        raise ValueError(path + ": interlaced or unusual bit depth")
    bpp = channels * depth // 8
    stride = width * bpp
    raw = np.frombuffer(zlib.decompress(b"".join(idat)), dtype=np.uint8).reshape(height, stride + 1)
    out = np.zeros((height, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(height):
        kind, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        if kind == 0:
            cur = line
        elif kind == 2:
            cur = (line + prev) & 0xFF
        elif kind == 1:  # Sub: a running sum per byte of the pixel
            cur = (np.cumsum(line.reshape(width, bpp), axis=0) & 0xFF).reshape(stride)
        else:  # Average (3) and Paeth (4): byte by byte
            cur = line.copy()
            for x in range(stride):
                a = cur[x - bpp] if x >= bpp else 0
                b = prev[x]
                if kind == 3:
                    cur[x] = (cur[x] + ((a + b) >> 1)) & 0xFF
                else:
                    c = prev[x - bpp] if x >= bpp else 0
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if (pa <= pb and pa <= pc) else (b if pb <= pc else c)
                    cur[x] = (cur[x] + pred) & 0xFF
        out[y] = cur
        prev = cur
    if depth == 16:
        img = out.reshape(height, width * channels, 2)
        img = (img[:, :, 0].astype(np.uint16) << 8) | img[:, :, 1]
        return img.reshape(height, width, channels).squeeze()
    return out.reshape(height, width, channels).squeeze()


def read_camera_info(path):
    """width, height and the camera matrix K of a ROS camera_info YAML file."""
    info, key = {}, None
    with open(path) as f:
        for line in f:
            text = line.strip()
            if text.startswith("image_width:"):
                info["width"] = int(text.split(":")[1])
            elif text.startswith("image_height:"):
                info["height"] = int(text.split(":")[1])
            elif not line.startswith(" ") and text.endswith(":"):
                key = text[:-1]
            elif key == "camera_matrix" and text.startswith("data:"):
                info["K"] = np.array(json.loads(text[5:].strip()), dtype=float).reshape(3, 3)
    return info


def plan(request):
    depth_mm = read_png(request["depth"]).astype(float)
    info = read_camera_info(request["camera_info"])
    K, X_BC = info["K"], np.array(request["X_BC"], dtype=float)
    gripper = request["gripper"]
    h, w = depth_mm.shape
    z = depth_mm / 1000.0
    valid = z > 0
    # Objects are told from the (grey) bin by colour saturation. The nearest saturated reading,
    # and the saturated region connected to it by depth steps below 1 cm (a flood fill over
    # 4-neighbours).
    rgb = read_png(request["rgb"]).astype(float)
    top, bottom = rgb.max(axis=2), rgb.min(axis=2)
    valid &= (top > 40) & ((top - bottom) > 0.3 * np.maximum(top, 1))
    nearest = np.where(valid, z, np.inf)
    if not np.isfinite(nearest).any():
        return {"handles": [], "detected": False, "reason": "no coloured object with depth in the image"}
    seed = np.unravel_index(np.argmin(nearest), nearest.shape)
    region = np.zeros_like(valid)
    region[seed] = True
    stack = [seed]
    while stack:
        y, x = stack.pop()
        for ny, nx in ((y + 1, x), (y - 1, x), (y, x + 1), (y, x - 1)):
            if 0 <= ny < h and 0 <= nx < w and valid[ny, nx] and not region[ny, nx] \
                    and abs(z[ny, nx] - z[y, x]) < 0.01:
                region[ny, nx] = True
                stack.append((ny, nx))
    vs, us = np.nonzero(region)
    if len(vs) < 50:
        return {"handles": [], "reason": "the nearest region has only %d pixels" % len(vs)}
    zs = z[vs, us]
    pts_c = np.stack([(us - K[0, 2]) / K[0, 0] * zs, (vs - K[1, 2]) / K[1, 1] * zs, zs], axis=1)
    pts_b = pts_c @ X_BC[:3, :3].T + X_BC[:3, 3]
    # Approach: the view direction, levelled; closing: horizontal, across it.
    view = X_BC[:3, 2].copy()
    view[2] = 0.0
    if np.linalg.norm(view) < 1e-6:
        return {"handles": [], "reason": "the camera looks straight down"}
    approach = view / np.linalg.norm(view)
    closing = np.cross([0.0, 0.0, 1.0], approach)
    span = pts_b @ closing
    width = float(span.max() - span.min())
    if width > gripper["max_opening"]:
        return {"handles": [], "reason": "the region is %.0f mm wide, the gripper opens %.0f mm"
                % (width * 1e3, gripper["max_opening"] * 1e3)}
    front = float((pts_b @ approach).min())
    centre_b = pts_b.mean(axis=0)
    # The tool centre half a pad height behind the visible front face.
    position = centre_b + (front + 0.5 * gripper["finger_depth"] - centre_b @ approach) * approach
    return {"handles": [{"position": position.tolist(), "approach": approach.tolist(),
                         "closing": closing.tolist(), "width": width, "score": float(len(vs))}]}


def main():
    for line in sys.stdin:
        request = json.loads(line)
        try:
            reply = plan(request)
        except Exception as e:  # any failure becomes an error reply, not a dead planner
            reply = {"error": "%s: %s" % (type(e).__name__, e)}
        reply["id"] = request["id"]
        sys.stdout.write(json.dumps(reply) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
