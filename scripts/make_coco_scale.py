#!/usr/bin/env python3
"""Writes a COCO instances file the size of instances_train2017.json (118,287 images, 860,001
annotations, about 450 MB) for measuring the loader at full scale:

    python3 scripts/make_coco_scale.py /tmp/coco_scale/instances_train2017.json [--clean]
    /usr/bin/time -v ./build/tests/data/coco_scale_load /tmp/coco_scale/instances_train2017.json

The statistics follow the real file: 80 categories listed *after* the annotations, images about
640 x 480, 7.3 annotations per image, polygons of 4..64 points with two decimals, about 1 % crowd
regions as uncompressed RLE, and the real file's degenerate cases: zero-area annotations,
four-coordinate polygons and points up to a pixel outside the image (clipped), plus a few that are
truly bad (points far outside), which the loader skips and counts. Deterministic (seed 0)."""
import random
import sys

N_IMAGES, N_ANNOTATIONS = 118_287, 860_001
COCO_NAMES = ("person bicycle car motorcycle airplane bus train truck boat traffic_light "
              "fire_hydrant stop_sign parking_meter bench bird cat dog horse sheep cow elephant "
              "bear zebra giraffe backpack umbrella handbag tie suitcase frisbee skis snowboard "
              "sports_ball kite baseball_bat baseball_glove skateboard surfboard tennis_racket "
              "bottle wine_glass cup fork knife spoon bowl banana apple sandwich orange broccoli "
              "carrot hot_dog pizza donut cake chair couch potted_plant bed dining_table toilet tv "
              "laptop mouse remote keyboard cell_phone microwave oven toaster sink refrigerator "
              "book clock vase scissors teddy_bear hair_drier toothbrush").split()


def main(path, clean=False):
    rng = random.Random(0)
    sizes = []
    with open(path, "w") as f:
        f.write('{"info": {"description": "synthetic COCO-scale file"}, "licenses": [], '
                '"images": [')
        for i in range(N_IMAGES):
            w, h = rng.choice([(640, 480), (640, 427), (480, 640), (640, 426), (500, 375)])
            sizes.append((w, h))
            f.write('%s{"license": 1, "file_name": "%012d.jpg", "height": %d, "width": %d, '
                    '"id": %d}' % ("," if i else "", i + 1, h, w, i + 1))
        f.write('], "annotations": [')
        bad = 0
        for a in range(N_ANNOTATIONS):
            image = rng.randrange(N_IMAGES)
            w, h = sizes[image]
            cat = rng.randrange(80) + 1
            kind = rng.random()
            if kind < 0.01:  # crowd: uncompressed RLE
                n = w * h
                runs, left = [], n
                while left > 0:
                    r = min(left, rng.randrange(1, 4000))
                    runs.append(r)
                    left -= r
                if len(runs) % 2 == 0:
                    runs.append(0)
                seg = '{"counts": [%s], "size": [%d, %d]}' % (",".join(map(str, runs)), h, w)
                crowd, area = 1, sum(runs[1::2])
            else:
                kind = rng.random()  # which degenerate case, if any
                if clean:
                    kind = 1.0
                cx, cy = rng.uniform(0, w), rng.uniform(0, h)
                rad = rng.uniform(2, min(w, h) / 3)
                npts = 2 if kind < 0.0002 else rng.randrange(4, 65)
                pts = []
                for k in range(npts):
                    x = min(max(cx + rng.uniform(-rad, rad), 0), w)
                    y = min(max(cy + rng.uniform(-rad, rad), 0), h)
                    pts += [x, y]
                if kind < 0.0004:  # a point up to 1 px outside: clipped
                    pts[0] = -rng.uniform(0, 1)
                elif kind < 0.00045:  # far outside: skipped
                    pts[0] = w + 50
                    bad += 1
                if kind < 0.0002:
                    bad += 1
                seg = "[[%s]]" % ",".join("%.2f" % v for v in pts)
                crowd = 0
                area = 0 if kind < 0.0006 else round(rng.uniform(10, 0.3 * w * h), 2)
            f.write('%s{"segmentation": %s, "area": %s, "iscrowd": %d, "image_id": %d, '
                    '"bbox": [0, 0, 1, 1], "category_id": %d, "id": %d}' %
                    ("," if a else "", seg, area, crowd, image + 1, cat, a + 1))
        f.write('], "categories": [')
        f.write(",".join('{"supercategory": "x", "id": %d, "name": "%s"}' %
                         (i + 1, n.replace("_", " ")) for i, n in enumerate(COCO_NAMES)))
        f.write("]}")
    print("%s: %d images, %d annotations, %d truly bad" % (path, N_IMAGES, N_ANNOTATIONS, bad))


if __name__ == "__main__":
    # --clean: no degenerate annotation at all (what a loader that rejects them can read).
    main(sys.argv[1], clean="--clean" in sys.argv[2:])
