# Run by test_tools inside Blender (blender -b --factory-startup --python-exit-code 1 --python
# import_motion.py -- KIND FILE BONES_CSV JUMPS_TXT [FPS FRAMES]): imports mocap's motion.bvh
# (KIND bvh) or motion.glb (KIND glb) with Blender's stock importer, then writes at every frame
# every bone's head and tail in world coordinates (BVH), or every object's world position (glTF
# nodes, as head and tail both) (BONES_CSV), and the largest frame-to-frame step of any Euler
# rotation curve with its name (JUMPS_TXT). The C++ test compares them with joints.csv.
import builtins
import math
import sys

import bpy

args = sys.argv[sys.argv.index("--") + 1:]
kind, path, bones_csv, jumps_txt = args[:4]

if kind == "bvh":
    # Debian's Blender 3.4 importer opens files with mode 'rU', which its Python 3.11 refuses
    # ("invalid mode"); its module gets an open() that drops the 'U'.
    import io_anim_bvh.import_bvh as import_bvh

    def open_without_u(file, mode="r", *args, **kwargs):
        return builtins.open(file, mode.replace("U", ""), *args, **kwargs)

    import_bvh.open = open_without_u
    bpy.ops.import_anim.bvh(filepath=path, global_scale=1.0, frame_start=1, use_fps_scale=False,
                            update_scene_fps=True, update_scene_duration=True, rotate_mode="NATIVE")
else:
    # Debian's Blender 3.4 glTF importer uses numpy.bool, which Debian 12's numpy 1.24 no
    # longer has; it is the builtin bool.
    import numpy

    if not hasattr(numpy, "bool") or numpy.bool is not bool:
        numpy.bool = bool
    # glTF keys are in seconds; the importer turns them into frames at the scene's rate.
    fps, frames = float(args[4]), int(args[5])
    bpy.context.scene.render.fps = int(round(fps))
    bpy.ops.import_scene.gltf(filepath=path)
    scene = bpy.context.scene
    with open(bones_csv, "w") as out:
        out.write("frame,bone,hx,hy,hz,tx,ty,tz\n")
        for frame in range(frames):
            scene.frame_set(frame)
            bpy.context.view_layer.update()
            for o in bpy.data.objects:
                p = o.matrix_world.translation
                out.write(f"{frame},{o.name},{p.x:.7f},{p.y:.7f},{p.z:.7f},{p.x:.7f},{p.y:.7f},{p.z:.7f}\n")
    with open(jumps_txt, "w") as out:
        out.write("0\nnone\n")
    sys.exit(0)

armature = next(o for o in bpy.data.objects if o.type == "ARMATURE")
action = armature.animation_data.action
first, last = (int(round(f)) for f in action.frame_range)
scene = bpy.context.scene
with open(bones_csv, "w") as out:
    out.write("frame,bone,hx,hy,hz,tx,ty,tz\n")
    for frame in range(first, last + 1):
        scene.frame_set(frame)
        bpy.context.view_layer.update()
        for bone in armature.pose.bones:
            h = armature.matrix_world @ bone.head
            t = armature.matrix_world @ bone.tail
            out.write(f"{frame - first},{bone.name},{h.x:.7f},{h.y:.7f},{h.z:.7f},{t.x:.7f},{t.y:.7f},{t.z:.7f}\n")

worst, where = 0.0, "none"
for curve in action.fcurves:
    if "rotation_euler" not in curve.data_path:
        continue
    values = [k.co[1] for k in curve.keyframe_points]
    for a, b in zip(values, values[1:]):
        step = abs(math.degrees(b - a))
        if step > worst:
            worst, where = step, f"{curve.data_path}[{curve.array_index}]"
with open(jumps_txt, "w") as out:
    out.write(f"{worst}\n{where}\n")
