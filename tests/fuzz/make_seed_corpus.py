#!/usr/bin/env python3
"""Writes the non-image seeds of tests/fuzz/corpus/ (run once from the project root; the output is
committed). Images and labels come from make_seed_images.cc. Every seed is a valid input or a
near miss, a few hundred bytes, so the fuzzer starts deep inside each reader."""
import json
import shutil
import struct
import zipfile
import zlib
from pathlib import Path

OUT = Path("tests/fuzz/corpus")


def write(target, name, data):
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())


# --- coco_mask: first byte selects (even: RLE string, odd: polygons), then height, width.
def rle_string(counts):  # COCO's compressed form (pycocotools rleToString)
    s = []
    for i, x in enumerate(counts):
        if i > 2:
            x -= counts[i - 2]
        more = True
        while more:
            c = x & 0x1F
            x >>= 5
            more = (x != -1) if (c & 0x10) else (x != 0)
            if more:
                c |= 0x20
            s.append(chr(c + 48))
    return "".join(s)


write("coco_mask", "rle_5x2", bytes([0, 4, 1]) + rle_string([3, 2, 5]).encode())
write("coco_mask", "rle_8x8", bytes([2, 7, 7]) + rle_string([10, 5, 3, 20, 26]).encode())
write("coco_mask", "rle_empty_first", bytes([4, 3, 3]) + rle_string([0, 16]).encode())
write("coco_mask", "rle_neg_delta", bytes([6, 9, 9]) + rle_string([50, 10, 5, 9, 26]).encode())


def polys(*ps):
    b = b""
    for p in ps:
        for v in p:
            b += struct.pack("<h", int(round(v * 4)))
        b += struct.pack("<hh", 0, 0)
    return b


write("coco_mask", "poly_square", bytes([1, 19, 19]) + polys([2, 2, 12, 2, 12, 12, 2, 12]))
write("coco_mask", "poly_two", bytes([3, 31, 31]) +
      polys([1, 1, 9, 1, 5, 8], [10.5, 10.25, 30, 12, 20, 31.5, 11, 25]))
write("coco_mask", "poly_edge", bytes([5, 9, 9]) + polys([-0.5, -0.5, 10.5, 0, 10, 10.5]))

# --- coco_instances: small instances files, including the degenerate cases of train2017.
cats = [{"id": 1, "name": "person"}, {"id": 18, "name": "dog"}]
images = [{"id": 1, "file_name": "1.jpg", "height": 40, "width": 60},
          {"id": 2, "file_name": "2.jpg", "height": 20, "width": 30}]
anns = [
    {"id": 1, "image_id": 1, "category_id": 18, "iscrowd": 0, "area": 400,
     "segmentation": [[10, 10, 30, 10, 30, 30, 10, 30]]},
    {"id": 2, "image_id": 1, "category_id": 18, "iscrowd": 1, "area": 40,
     "segmentation": {"size": [40, 60], "counts": [1600, 40, 760]}},
    {"id": 3, "image_id": 2, "category_id": 18, "iscrowd": 0, "area": 100,
     "segmentation": {"size": [20, 30], "counts": rle_string([100, 10, 50, 5, 435])}},
    {"id": 4, "image_id": 2, "category_id": 1, "iscrowd": 0, "area": 0,
     "segmentation": [[1, 1, 5, 5]]},
    {"id": 5, "image_id": 2, "category_id": 18, "iscrowd": 0, "area": 30,
     "segmentation": [[-1, 0, 30.6, 0, 30.6, 20.9, 0, 20]]},
]
write("coco_instances", "basic.json", json.dumps(
    {"info": {"year": 2017}, "licenses": [], "images": images, "annotations": anns,
     "categories": cats}))
write("coco_instances", "categories_last.json", json.dumps(
    {"annotations": anns[:2], "images": images[:1], "categories": cats}))
write("coco_instances", "strict.json", " " + json.dumps(
    {"images": images, "annotations": anns[:3], "categories": cats}))
write("coco_instances", "bad.json", json.dumps(
    {"images": images, "annotations": [anns[0], 7, {"id": 9}, {"id": 10, "image_id": 99,
     "category_id": 18, "segmentation": []}], "categories": cats}))

# --- encoder_description: the committed descriptions plus a tokens tap.
for p in Path("encoders/descriptions").glob("*.json"):
    shutil.copy(p, OUT / "encoder_description" / p.name)
write("encoder_description", "vit_tokens.json", json.dumps(
    {"name": "vit", "model": "vit.onnx", "input_multiple": 14, "channel_order": "bgr",
     "scale": 1.0, "mean": [0, 0, 0], "std": [1, 2, 3], "default_tap": "tokens",
     "taps": {"tokens": {"channels": 8, "stride": 14, "layout": "tokens", "prefix_tokens": 5}}}))


# --- npy: versions 1-3, f4 / f8, the three accepted shapes.
def npy(descr, shape, values, version=1):
    header = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (descr, shape)
    pre = 10 if version == 1 else 12
    header += " " * ((64 - (pre + len(header) + 1) % 64) % 64) + "\n"
    out = b"\x93NUMPY" + bytes([version, 0])
    out += struct.pack("<H" if version == 1 else "<I", len(header)) + header.encode("latin1")
    return out + struct.pack("<%d%s" % (len(values), descr[-2] == "f" and descr[-1] == "4"
                                        and "f" or "d"), *values)


write("npy", "f4_2x3.npy", npy("<f4", "(2, 3)", [0, 1, 2, 3, 4, 5.5]))
write("npy", "f8_4.npy", npy("<f8", "(4,)", [1, -1, 1e30, 0.25]))
write("npy", "f4_1x2x2_v2.npy", npy("<f4", "(1, 2, 2)", [1, 2, 3, 4], version=2))
write("npy", "f8_1x1_v3.npy", npy("<f8", "(1, 1)", [7], version=3))


# --- archive: the first byte tells the target to fix up the CRC (low bit set) or not.
def archive(entries):
    b = b"FLOWCLAS" + struct.pack("<II", 1, len(entries))
    for name, kind, payload in entries:
        b += struct.pack("<I", len(name)) + name.encode() + bytes([kind]) + payload
    return b + struct.pack("<I", zlib.crc32(b) & 0xFFFFFFFF)


def tensor(dims, values, f="f"):
    return bytes([len(dims)]) + struct.pack("<%dq" % len(dims), *dims) + \
        struct.pack("<%d%s" % (len(values), f), *values)


a = archive([("mu", 1, tensor([1, 2, 1, 1], [0.5, -0.5])),
             ("flow.0.w", 2, tensor([2, 2], [1, 2, 3, 4], "d")),
             ("step", 3, struct.pack("<Q", 2) + struct.pack("<2q", 1200, -1)),
             ("config", 4, struct.pack("<Q", 5) + b"hello")])
write("archive", "checkpoint_fixcrc", b"\x01" + a)
write("archive", "checkpoint_asis", b"\x00" + a)
write("archive", "empty_fixcrc", b"\x01" + archive([]))
write("archive", "scalar_fixcrc", b"\x01" + archive([("s", 1, tensor([], [3.0]))]))

# --- pth / safetensors: the committed weight-file fixtures that fit libFuzzer's 64 KB inputs.
# pth's first byte: bit 0 = the rest is a bare pickle (the target zips it), bit 1 = read under
# "state_dict", bit 2 = opaque globals (tests/fuzz/pth_fuzz.cc).
VIT = Path("tests/reference/fixtures/vit")


def pickle_of(path):
    with zipfile.ZipFile(path) as z:
        return z.read(next(n for n in z.namelist() if n.endswith("data.pkl")))


for name, flags in [("dtypes.pth", 0), ("rein_a.pth", 0), ("rein_mmengine.pth", 2),
                    ("lightning_like.ckpt", 6), ("hostile_global.pth", 0),
                    ("hostile_opcode.pth", 0), ("hostile_deflate.pth", 0)]:
    write("pth", name, bytes([flags]) + (VIT / name).read_bytes())
for name, flags in [("dtypes.pth", 1), ("rein_mmengine.pth", 3), ("lightning_like.ckpt", 7)]:
    write("pth", name.split(".")[0] + ".pkl", bytes([flags]) + pickle_of(VIT / name))
write("safetensors", "dtypes.safetensors", (VIT / "dtypes.safetensors").read_bytes())
hdr = json.dumps({"__metadata__": {"format": "pt"},
                  "a": {"dtype": "F16", "shape": [2, 2], "data_offsets": [0, 8]},
                  "b": {"dtype": "BF16", "shape": [3], "data_offsets": [8, 14]},
                  "c": {"dtype": "I64", "shape": [], "data_offsets": [16, 24]}}).encode()
write("safetensors", "mixed.safetensors", struct.pack("<Q", len(hdr)) + hdr + bytes(range(24)))

# --- official_checkpoint: the small released-layout fixtures (tests/reference/
# make_official_checkpoint_fixtures.py), the valid one and each near miss.
for path in sorted(Path("tests/reference/fixtures/official").glob("small_*.ckpt")):
    write("official_checkpoint", path.name, path.read_bytes())
