"""skelpm LODs for Blender: builds levels of detail for the selected armature's meshes with
skelpm.build and imports them, skinned to the same armature.

As an add-on: Edit > Preferences > Add-ons > Install... this file, enable "skelpm LODs"; select an
armature (or one of its meshes) and run Object > skelpm: Build LODs (F3: "skelpm"). If Blender's
Python cannot import skelpm, set the add-on's "skelpm path" preference (or the SKELPM_PYTHONPATH
environment variable) to the folder that holds the skelpm package (the site-packages it was
pip-installed into: python3 -c "import skelpm, os; print(os.path.dirname(os.path.dirname(skelpm.__file__)))").
Debian 12's Blender uses the system python3.11, so a skelpm built for /usr/bin/python3 loads.

Headless (what python/tests/test_blender.py runs):

    blender -b --factory-startup --python examples/blender/skelpm_lod.py -- \
        --import assets/hand.glb --ratios 0.5,0.25,0.1 --out out/blender --summary out/blender/summary.json

imports the glTF into an empty scene, selects its armature, runs the operator and writes a JSON
summary of the objects it made (and out/blender/lods.blend).

What the operator does: exports the armature and its skinned meshes (with their animations) to
OUT/NAME.glb through Blender's glTF exporter; skelpm.build writes the progressive-mesh container
OUT/NAME.pm.glb (for engines that read it) and one plain skinned glTF per ratio
(OUT/NAME_LOD1.glb ...); each is imported, its meshes renamed MESH_LOD<i>, moved to a collection
"NAME LODs", parented to the original armature (their vertex groups are its bone names) and the
imported armature copy removed. Each LOD object records skelpm_ratio and skelpm_triangles.
"""
import json
import os
import sys
import tempfile

bl_info = {
    "name": "skelpm LODs",
    "author": "skelpm",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Object > skelpm: Build LODs",
    "description": "Levels of detail for skinned meshes, measured over the animation (skelpm.build)",
    "category": "Object",
}

import bpy  # noqa: E402
import numpy as np  # noqa: E402

# Debian 12's Blender 3.4 glTF add-on still uses np.bool, which numpy 1.24 (Debian's) removed.
if not hasattr(np, "bool"):
    np.bool = bool


def _import_skelpm(extra_path=""):
    for path in (extra_path, os.environ.get("SKELPM_PYTHONPATH", "")):
        if path and path not in sys.path:
            sys.path.insert(0, path)
    import skelpm  # noqa: F401  (raises ImportError with the reason)
    return skelpm


def _armature_of(context):
    obj = context.active_object
    if obj is None:
        return None
    if obj.type == "ARMATURE":
        return obj
    for m in getattr(obj, "modifiers", []):
        if m.type == "ARMATURE" and m.object is not None:
            return m.object
    return obj.parent if obj.parent is not None and obj.parent.type == "ARMATURE" else None


def _skinned_meshes(armature):
    return [o for o in bpy.data.objects if o.type == "MESH" and
            any(m.type == "ARMATURE" and m.object == armature for m in o.modifiers)]


def _triangles(obj):
    return sum(len(p.vertices) - 2 for p in obj.data.polygons)


class SKELPM_AddonPreferences(bpy.types.AddonPreferences):
    bl_idname = __name__
    skelpm_path: bpy.props.StringProperty(name="skelpm path", subtype="DIR_PATH",
                                          description="Folder holding the skelpm package, if Blender cannot import it")

    def draw(self, context):
        self.layout.prop(self, "skelpm_path")


class OBJECT_OT_skelpm_build_lods(bpy.types.Operator):
    """Build levels of detail for the selected armature's meshes with skelpm and import them"""

    bl_idname = "object.skelpm_build_lods"
    bl_label = "skelpm: Build LODs"
    bl_options = {"REGISTER", "UNDO"}

    ratios: bpy.props.StringProperty(name="Ratios", default="0.5,0.25,0.1",
                                     description="Fractions of the triangles, one LOD each")
    output_dir: bpy.props.StringProperty(name="Output folder", subtype="DIR_PATH", default="",
                                         description="Where the .glb files go (default: beside the .blend, else a temporary folder)")
    threads: bpy.props.IntProperty(name="Threads", default=0, min=0, description="Build threads, 0 = every core")

    @classmethod
    def poll(cls, context):
        return _armature_of(context) is not None

    def execute(self, context):
        prefs = context.preferences.addons.get(__name__)
        try:
            skelpm = _import_skelpm(prefs.preferences.skelpm_path if prefs else "")
        except ImportError as e:
            self.report({"ERROR"}, f"cannot import skelpm ({e}); set the add-on's skelpm path")
            return {"CANCELLED"}
        try:
            ratios = [float(r) for r in self.ratios.split(",") if r.strip()]
        except ValueError:
            self.report({"ERROR"}, f"Ratios: {self.ratios!r} is not a comma-separated list of fractions")
            return {"CANCELLED"}
        armature = _armature_of(context)
        meshes = _skinned_meshes(armature)
        if not meshes:
            self.report({"ERROR"}, f"{armature.name} deforms no mesh")
            return {"CANCELLED"}
        out = bpy.path.abspath(self.output_dir) if self.output_dir else (
            os.path.join(os.path.dirname(bpy.data.filepath), "skelpm") if bpy.data.filepath
            else tempfile.mkdtemp(prefix="skelpm-"))
        os.makedirs(out, exist_ok=True)
        name = bpy.path.clean_name(armature.name)
        source = os.path.join(out, name + ".glb")

        # The armature and its meshes, with their animations, as glTF.
        bpy.ops.object.mode_set(mode="OBJECT") if context.mode != "OBJECT" else None
        bpy.ops.object.select_all(action="DESELECT")
        for o in [armature] + meshes:
            o.select_set(True)
        context.view_layer.objects.active = armature
        bpy.ops.export_scene.gltf(filepath=source, export_format="GLB", use_selection=True, export_skins=True,
                                  export_animations=True, export_apply=False)

        try:
            container = skelpm.build(source, os.path.join(out, name + ".pm.glb"), threads=self.threads, report=False)
            built = [(r, skelpm.build(source, os.path.join(out, f"{name}_LOD{i}.glb"), ratio=r, threads=self.threads,
                                      report=False)) for i, r in enumerate(ratios, start=1)]
        except (skelpm.Error, ValueError) as e:
            self.report({"ERROR"}, f"skelpm: {e}")
            return {"CANCELLED"}
        for w in container.warnings:
            self.report({"WARNING"}, f"skelpm: {w}")

        collection = bpy.data.collections.get(f"{name} LODs") or bpy.data.collections.new(f"{name} LODs")
        if collection.name not in context.scene.collection.children:
            context.scene.collection.children.link(collection)
        for i, (ratio, result) in enumerate(built, start=1):
            before = set(bpy.data.objects)
            bpy.ops.import_scene.gltf(filepath=result.output)
            made = [o for o in bpy.data.objects if o not in before]
            for o in made:
                if o.type != "MESH":
                    continue
                stem = o.name.rsplit(".", 1)[0] if o.name.rsplit(".", 1)[-1].isdigit() else o.name
                o.name = f"{stem}_LOD{i}"
                for m in o.modifiers:
                    if m.type == "ARMATURE":
                        m.object = armature
                world = o.matrix_world.copy()
                o.parent = armature
                o.matrix_world = world
                o["skelpm_ratio"] = ratio
                o["skelpm_triangles"] = _triangles(o)
                for c in list(o.users_collection):
                    c.objects.unlink(o)
                collection.objects.link(o)
            # The imported armature copy and its empties: the LODs follow the original.
            for o in made:
                if o.type != "MESH":
                    bpy.data.objects.remove(o, do_unlink=True)
        self.report({"INFO"}, f"skelpm: {container.line}; {len(built)} LOD(s) in {out}")
        return {"FINISHED"}


def _menu(self, context):
    self.layout.operator(OBJECT_OT_skelpm_build_lods.bl_idname)


_classes = (SKELPM_AddonPreferences, OBJECT_OT_skelpm_build_lods)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.VIEW3D_MT_object.append(_menu)


def unregister():
    bpy.types.VIEW3D_MT_object.remove(_menu)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)


def _headless(argv):
    import argparse
    parser = argparse.ArgumentParser(prog="skelpm_lod.py", description="skelpm LODs, headless")
    parser.add_argument("--import", dest="source", required=True, help="a skinned .glb/.gltf to import")
    parser.add_argument("--ratios", default="0.5,0.25,0.1")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--summary", required=True, help="JSON summary of what was made")
    args = parser.parse_args(argv)
    register()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.abspath(args.source))
    armature = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    bpy.context.view_layer.objects.active = armature
    originals = {o.name for o in bpy.data.objects}
    status = bpy.ops.object.skelpm_build_lods(ratios=args.ratios, output_dir=os.path.abspath(args.out))
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(os.path.abspath(args.out), "lods.blend"))
    summary = {
        "status": sorted(status),
        "armature": armature.name,
        "originals": {o.name: _triangles(o) for o in bpy.data.objects if o.type == "MESH" and o.name in originals},
        "lods": [{"name": o.name, "triangles": _triangles(o), "ratio": o.get("skelpm_ratio"),
                  "parent": o.parent.name if o.parent else None,
                  "armature_modifier": [m.object.name for m in o.modifiers if m.type == "ARMATURE" and m.object],
                  "vertex_groups": len(o.vertex_groups), "collection": [c.name for c in o.users_collection]}
                 for o in bpy.data.objects if o.type == "MESH" and o.name not in originals],
        "objects": sorted(o.name for o in bpy.data.objects),
        "files": sorted(os.listdir(args.out)),
    }
    with open(args.summary, "w") as f:
        json.dump(summary, f, indent=1)
    print("skelpm_lod: wrote", args.summary)


if __name__ == "__main__":
    if "--" in sys.argv:
        try:
            _headless(sys.argv[sys.argv.index("--") + 1:])
        except BaseException:
            import traceback
            traceback.print_exc()
            sys.stdout.flush()
            os._exit(1)  # blender -b would otherwise exit 0 after a failed script
    else:
        register()
