"""Material folders and index.json from the unpacked threejs-materials wheel.

usage: threejs-index.py PACKAGE_DIR OUT_DIR

Each folder of pbr_properties/_assets is one texture set (color, OpenGL
normal, true roughness); the factories in pbr_properties/*.py name the
materials that use it, their source and licence, and whether they are metal.
A metal finish gets a constant metallic map (and no color map: the default
base color). Sets are split whole into train and validation (VALIDATION).
The index has the schema of matmip-dataset's (trainer/src/dataset.rs).
"""
import json
import os
import re
import struct
import sys
import zlib

# Validation sets: strong sub-texel normal detail from every family.
VALIDATION = {"leather", "felt", "corrugated_cardboard", "foamboard", "_brush", "_rough",
              "oak", "walnut", "osb", "pine", "_fdm_skin"}


def constant_png(path, width, height, value):
    """An 8-bit greyscale PNG of one value."""
    row = b"\x00" + bytes([value]) * width
    chunk = lambda kind, data: struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(row * height, 9)) + chunk(b"IEND", b""))


def png_size(path):
    with open(path, "rb") as f:
        return struct.unpack(">II", f.read(24)[16:24])


def factories(package):
    """asset folder -> [(material id, source url, licence, metalness)]."""
    uses = {}
    props = os.path.join(package, "pbr_properties")
    for name in sorted(os.listdir(props)):
        if not name.endswith(".py"):
            continue
        text = open(os.path.join(props, name)).read()
        for block in text.split("PbrProperties.from_dict")[1:]:
            folder = re.search(r"_ASSETS / '([^']*)'", block)
            if not folder:
                continue
            field = lambda key: (re.search(r"'%s': '([^']*)'" % key, block) or [None, ""])[1]
            metal = re.search(r"'metalness': ([0-9.]+)", block)
            uses.setdefault(folder.group(1), []).append((field("id"), field("url"), field("license"), float(metal.group(1)) if metal else 0.0))
    return uses


def main(package, out):
    assets = os.path.join(package, "pbr_properties", "_assets")
    uses = factories(package)
    package_licence = "Apache-2.0 (the threejs-materials package licence; the set names no other)"
    materials = []
    for folder in sorted(os.listdir(assets)):
        src = os.path.join(assets, folder)
        name = folder.strip("_") or folder
        dst = os.path.join(out, name)
        os.makedirs(dst, exist_ok=True)
        users = uses.get(folder, [])
        licences = sorted({u[2] for u in users if u[2]})
        urls = sorted({u[1] for u in users if u[1]})
        metal = bool(users) and all(u[3] >= 1.0 for u in users)
        links = {"color.png": f"{name}_Color.png", "normal.png": f"{name}_NormalGL.png", "roughness.png": f"{name}_Roughness.png"}
        for file, link in links.items():
            path = os.path.join(src, file)
            target = os.path.join(dst, link)
            if os.path.isfile(path) and not os.path.lexists(target):
                os.symlink(os.path.abspath(path), target)
        if metal:
            metallic = os.path.join(dst, f"{name}_Metallic.png")
            if not os.path.exists(metallic):
                constant_png(metallic, *png_size(os.path.join(src, "normal.png")), 255)
        color = os.path.join(dst, links["color.png"])
        materials.append({
            "folder": os.path.abspath(dst),
            "pack": "threejs-materials/" + name,
            "split": "validation" if folder in VALIDATION else "train",
            "set": {"pack": "threejs-materials/" + name, "name": name,
                    "color": os.path.abspath(color) if os.path.lexists(color) else None,
                    "normal": os.path.abspath(os.path.join(dst, links["normal.png"])), "specular": None, "height": None},
            "licence": "; ".join(licences) + (" (" + ", ".join(urls) + ")" if urls else "") if licences else package_licence,
            "used_by": [u[0] for u in users],
        })
    index = {
        "roughness": "measured: the sets' own roughness maps",
        "normal_convention": "gl (three.js and ambientCG NormalGL)",
        "validation_packs": sorted("threejs-materials/" + (f.strip("_") or f) for f in VALIDATION),
        "materials": materials,
    }
    with open(os.path.join(out, "index.json"), "w") as f:
        json.dump(index, f, indent=2)
    val = sum(m["split"] == "validation" for m in materials)
    print(f"{len(materials)} threejs-materials sets ({len(materials) - val} train, {val} validation) in {out}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
