"""Off-screen ParaView-style picture of one frame of a run's VTK output: particles coloured by
speed, the walls posed at that frame (moving ones solid, box tanks as wireframes).

    pip install pyvista
    polywall run examples/paddle/scene.toml --out /tmp/paddle --duration 0.5
    python examples/viewers/pyvista_particles.py /tmp/paddle 15 paddle.png

(docs/figures/paddle_vtk_frame15.png was made this way.)
"""
import sys, pyvista as pv, xml.etree.ElementTree as ET, os
run = sys.argv[1]; frame = int(sys.argv[2]); png = sys.argv[3]
pv.OFF_SCREEN = True
p = pv.Plotter(off_screen=True, window_size=(1000, 750))
parts = pv.read(os.path.join(run, f"frames/frame_{frame:05d}.vtu"))
parts["speed"] = (parts["velocity"]**2).sum(axis=1)**0.5
p.add_mesh(parts, scalars="speed", render_points_as_spheres=True, point_size=6, cmap="viridis",
           scalar_bar_args={"title": "speed (m/s)"})
for name in sorted(os.listdir(run)):
    if name.startswith("walls_") and name.endswith(".pvd"):
        ds = ET.parse(os.path.join(run, name)).getroot().find("Collection").findall("DataSet")
        # the entry at this frame (a static wall lists frame 0 only)
        f = ds[min(frame, len(ds) - 1)].get("file")
        m = pv.read(os.path.join(run, f))
        if "box" in name:
            p.add_mesh(m, style="wireframe", color="gray", line_width=1)
        else:
            p.add_mesh(m, color="orange", opacity=1.0)
p.camera_position = [(0.55, -0.55, 0.5), (0, 0, 0.06), (0, 0, 1)]
p.add_text(f"paddle example, frame {frame} (VTK output, pyvista)", font_size=10)
p.screenshot(png)
print("wrote", png)
