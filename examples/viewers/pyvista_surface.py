"""Off-screen picture of a reconstructed surface coloured by speed, with the moving walls.

    polywall surface /tmp/paddle --frame 15
    python examples/viewers/pyvista_surface.py /tmp/paddle 15 surface.png

(docs/figures/paddle_surface_frame15.png was made this way.)
"""
import sys, os, pyvista as pv
run, frame, png = sys.argv[1], int(sys.argv[2]), sys.argv[3]
p = pv.Plotter(off_screen=True, window_size=(1000, 750))
s = pv.read(os.path.join(run, f"surface/surface_{frame:05d}.vtu"))
name = [n for n in s.point_data.keys()][0]
s["speed"] = (s[name]**2).sum(axis=1)**0.5
p.add_mesh(s.extract_surface(), scalars="speed", cmap="viridis", smooth_shading=True, scalar_bar_args={"title": "speed (m/s)"})
import xml.etree.ElementTree as ET
for n in sorted(os.listdir(run)):
    if n.startswith("walls_") and n.endswith(".pvd") and "box" not in n:
        ds = ET.parse(os.path.join(run, n)).getroot().find("Collection").findall("DataSet")
        p.add_mesh(pv.read(os.path.join(run, ds[min(frame, len(ds)-1)].get("file"))), color="orange")
p.camera_position = [(0.55, -0.55, 0.5), (0, 0, 0.06), (0, 0, 1)]
p.add_text(f"paddle example, surface of frame {frame} (polywall surface, pyvista)", font_size=10)
p.screenshot(png); print("wrote", png)
