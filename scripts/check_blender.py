"""Blender's view of a DynaFeX GLB, against DynaFeX's own deformation.

Run by scripts/check-blender with Blender as a Python module (PyPI bpy):
    python check_blender.py GLB REST.obj FPS K1:POSED1.obj [K2:POSED2.obj ...] [--render PNG K]
Imports GLB with Blender's own glTF importer, checks that the morph target names survive as
shape keys, and at each frame K that every vertex Blender evaluates (shape keys, node rotations,
parenting) lies where DynaFeX put it (POSEDk.obj, from `dynafex face-pose --clip`), within 1e-4
of the head's height. Vertices are matched by their rest position (REST.obj, the face's mesh).
Prints one line per check and exits 1 on any failure.
"""

import json
import struct
import sys

import bpy
import mathutils
from mathutils.kdtree import KDTree


def read_obj(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                x, y, z = line.split()[1:4]
                out.append((float(x), float(y), float(z)))
    return out


def target_names(glb):
    with open(glb, "rb") as f:
        data = f.read()
    (length,) = struct.unpack_from("<I", data, 12)
    doc = json.loads(data[20 : 20 + length])
    return doc["meshes"][0].get("extras", {}).get("targetNames", [])


def to_gltf(v):
    # Blender's importer turns glTF's +Y up into +Z up: (x, y, z) -> (x, -z, y).
    return (v[0], v[2], -v[1])


def import_glb(glb, fps):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = fps
    bpy.ops.import_scene.gltf(filepath=glb)
    return [o for o in bpy.context.scene.objects if o.type == "MESH"]


def world_vertices(objects):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    out = {}
    for o in objects:
        ev = o.evaluated_get(depsgraph)
        mesh = ev.to_mesh()
        m = ev.matrix_world
        out[o.name] = [to_gltf(m @ v.co) for v in mesh.vertices]
        ev.to_mesh_clear()
    return out


def reexport(src, dst):
    """A rig made in Blender: the GLB imported, then written by Blender's own glTF exporter
    (shape keys as morph targets; vertices split at seams and renumbered)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=src)
    bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB", export_morph=True, export_animations=False)
    keys = sum(len(o.data.shape_keys.key_blocks) - 1 for o in bpy.context.scene.objects if o.type == "MESH" and o.data.shape_keys)
    print(f"Blender wrote {dst} with {keys} shape keys")


def rescaled(obj, dst):
    """The head as a scene in other units writes it: the OBJ imported, its object scaled to a
    hundredth and moved (left on the node, not applied), written by Blender's glTF exporter."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=obj)
    for o in bpy.context.scene.objects:
        if o.type == "MESH":
            o.scale = (0.01, 0.01, 0.01)
            o.location = (0.3, -0.2, 1.5)
    bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB", export_animations=False)
    print(f"Blender wrote {dst} at a hundredth of the scale, moved")


def make_rig(obj, map_path, dst):
    """A rig made by hand in Blender: the head's OBJ imported, shape keys of its own names posed
    there with bpy (jaw, grins, brows, pucker), written by Blender's own glTF exporter."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=obj)
    rest = read_obj(obj)
    with open(map_path) as f:
        points = {k: v for k, v in json.load(f).items() if isinstance(v, int)}
    at = lambda fp: rest[points[fp]]
    height = max(p[1] for p in rest) - min(p[1] for p in rest)
    line = 0.5 * (at("8.3")[1] + at("8.4")[1])
    chin = at("2.1")[1]
    front = at("9.3")[2] - 0.25 * height

    def near(centre, radius):
        return lambda p: max(0.0, 1.0 - sum((a - b) ** 2 for a, b in zip(p, centre)) ** 0.5 / radius)

    jaw = lambda p: min(1.0, max(0.0, (line - p[1]) / (line - chin))) if p[2] > front else 0.0
    shapes = {
        # (name, weight of a vertex at OBJ position p, displacement in OBJ axes at weight 1)
        "JawDrop": (jaw, (0.0, -0.06 * height, -0.01 * height)),
        "GrinL": (near(at("8.3"), 0.08 * height), (0.012 * height, 0.015 * height, -0.004 * height)),
        "GrinR": (near(at("8.4"), 0.08 * height), (-0.012 * height, 0.015 * height, -0.004 * height)),
        "BrowLift": (
            lambda p: max(near(at("4.3"), 0.1 * height)(p), near(at("4.4"), 0.1 * height)(p)),
            (0.0, 0.02 * height, 0.0),
        ),
        "Pucker": (near([0.5 * (a + b) for a, b in zip(at("8.1"), at("8.2"))], 0.07 * height), (0.0, 0.0, 0.02 * height)),
    }
    objects = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    # The importer turns the head upright by the object's rotation: bake it into the vertices,
    # so that they and the shapes' displacements are in the scene's axes.
    for o in objects:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objects[0]
    bpy.ops.object.transform_apply(location=True, rotation=True, scale=True)
    for o in objects:
        o.shape_key_add(name="Basis")
        for name, (weight, d) in shapes.items():
            key = o.shape_key_add(name=name, from_mix=False)
            for v, point in zip(o.data.vertices, key.data):
                p = to_gltf(o.matrix_world @ v.co)
                w = weight(p)
                if w > 0.0:
                    point.co = v.co + mathutils.Vector((d[0], -d[2], d[1])) * w
    bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB", export_morph=True, export_animations=False)
    print(f"Blender wrote {dst} with {len(shapes)} shape keys of its own: {', '.join(shapes)}")


def driven(glb, shape, fps):
    """A GLB DynaFeX drove: its shape keys survive Blender's import and `shape` moves."""
    import_glb(glb, fps)
    best = 0.0
    names = []
    for o in bpy.context.scene.objects:
        if o.type != "MESH" or not o.data.shape_keys:
            continue
        names += [kb.name for kb in o.data.shape_keys.key_blocks][1:]
        kb = o.data.shape_keys.key_blocks.get(shape)
        if kb is None:
            continue
        scene = bpy.context.scene
        for k in range(scene.frame_start, scene.frame_end + 1, 5):
            scene.frame_set(k)
            best = max(best, kb.value)
    ok = shape in names and best > 0.2
    print(f"{glb}: {len(names)} shape keys; {shape} reaches {best:.2f} ({'ok' if ok else 'FAIL'})")
    sys.exit(0 if ok else 1)


def main():
    args = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    if args[0] == "--reexport":
        reexport(args[1], args[2])
        return
    if args[0] == "--rescaled":
        rescaled(args[1], args[2])
        return
    if args[0] == "--make-rig":
        make_rig(args[1], args[2], args[3])
        return
    if args[0] == "--driven":
        driven(args[1], args[2], int(args[3]))
        return
    render = None
    if "--render" in args:
        i = args.index("--render")
        render = (args[i + 1], int(args[i + 2]))
        args = args[:i] + args[i + 3 :]
    glb, rest_obj, fps = args[0], args[1], int(args[2])
    frames = [(int(a.split(":", 1)[0]), a.split(":", 1)[1]) for a in args[3:]]
    failed = False

    rest = read_obj(rest_obj)
    height = max(p[1] for p in rest) - min(p[1] for p in rest)
    tolerance = 1e-4 * height

    # First import: the rest pose, with the animation taken away.
    objects = import_glb(glb, fps)
    for o in list(bpy.context.scene.objects):
        if o.animation_data:
            o.animation_data_clear()
        o.rotation_mode = "QUATERNION"
        o.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
        if o.type == "MESH" and o.data.shape_keys:
            o.data.shape_keys.animation_data_clear()
            for kb in o.data.shape_keys.key_blocks:
                kb.value = 0.0
    bpy.context.scene.frame_set(0)
    rest_world = world_vertices(objects)

    # Second import: the animation as Blender plays it.
    objects = import_glb(glb, fps)
    face = next(o for o in objects if o.data.shape_keys)
    names = [kb.name for kb in face.data.shape_keys.key_blocks][1:]
    want = target_names(glb)
    ok = names == want
    failed |= not ok
    print(f"shape keys: {len(names)} imported, {len(want)} in the GLB, names {'match' if ok else 'DIFFER'}")

    tree = KDTree(len(rest))
    for i, p in enumerate(rest):
        tree.insert(p, i)
    tree.balance()
    match = {}
    for name, verts in rest_world.items():
        # Every mesh vertex of ours within rounding of this rest position (coincident vertices
        # may move apart: any of them is a right answer).
        match[name] = [
            [i for (_, i, _) in tree.find_range(v, max(tolerance, 1e-6))] or [tree.find(v)[1]] for v in verts
        ]
    for k, posed_obj in frames:
        posed = read_obj(posed_obj)
        bpy.context.scene.frame_set(k)
        got = world_vertices(objects)
        worst = 0.0
        moved = 0.0
        count = 0
        for name, verts in got.items():
            for v, candidates in zip(verts, match[name]):
                d = min((mathutils.Vector(v) - mathutils.Vector(posed[i])).length for i in candidates)
                worst = max(worst, d)
                moved = max(moved, (mathutils.Vector(v) - mathutils.Vector(rest[candidates[0]])).length)
                count += 1
        # A frame where nothing moved would prove nothing.
        ok = worst <= tolerance and moved > 100 * tolerance
        failed |= not ok
        print(
            f"frame {k}: {count} vertices moved up to {moved / height:.4f} of the head's height; "
            f"Blender's worst {worst / height:.2e} off DynaFeX's ({'ok' if ok else 'FAIL'}, limit 1e-4)"
        )

    if render:
        path, k = render
        scene = bpy.context.scene
        scene.frame_set(k)
        lo = [min(p[i] for p in rest) for i in range(3)]
        hi = [max(p[i] for p in rest) for i in range(3)]
        centre = [(a + b) / 2 for a, b in zip(lo, hi)]
        # glTF (x, y, z) is Blender (x, -z, y); the face looks down glTF's +z, Blender's -y.
        target = mathutils.Vector((centre[0], -centre[2], centre[1] + 0.1 * height))
        cam_data = bpy.data.cameras.new("camera")
        cam_data.lens = 85
        cam = bpy.data.objects.new("camera", cam_data)
        scene.collection.objects.link(cam)
        cam.location = target + mathutils.Vector((0.0, -3.2 * height, 0.0))
        cam.rotation_euler = (1.5708, 0.0, 0.0)
        scene.camera = cam
        for name, offset, energy in [("key", (-1.0, -2.0, 1.5), 60.0), ("fill", (1.5, -1.5, 0.5), 20.0)]:
            light_data = bpy.data.lights.new(name, "AREA")
            light_data.energy = energy * height * height
            light_data.size = height
            light = bpy.data.objects.new(name, light_data)
            light.location = target + mathutils.Vector(offset) * height
            light.rotation_euler = (target - light.location).to_track_quat("-Z", "Y").to_euler()
            scene.collection.objects.link(light)
        world = bpy.data.worlds.new("world")
        world.color = (0.05, 0.06, 0.08)
        scene.world = world
        scene.view_settings.view_transform = "Standard"
        scene.render.engine = "CYCLES"
        scene.cycles.device = "CPU"
        scene.cycles.samples = 24
        scene.render.resolution_x = 512
        scene.render.resolution_y = 512
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        print(f"rendered frame {k} to {path}")

    sys.exit(1 if failed else 0)


main()
