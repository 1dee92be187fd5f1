"""Reads polywall's VTK output with the VTK library itself (pip package `vtk`) and prints
what it found as JSON, for tests/readers.rs.

  python vtk_dump.py vtu FILE  -> {"points": [[x,y,z]..], "cell_types": [..],
                                   "cells": [[i..]..], "arrays": {name: {"type": vtk type name,
                                   "components": c, "values": [..]}}}
  python vtk_dump.py pvd FILE  -> {"datasets": [{"timestep": t, "file": f}],
                                   "vtk_points": [points of each listed file as VTK read it]}
"""

import json
import os
import sys
import xml.etree.ElementTree as ET

from vtkmodules.vtkCommonCore import vtkVersion
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader


def dump_array(a):
    n, c = a.GetNumberOfTuples(), a.GetNumberOfComponents()
    typ = a.GetDataTypeAsString()
    conv = float if typ in ("float", "double") else int
    vals = [conv(a.GetComponent(i, k)) for i in range(n) for k in range(c)]
    if c > 1:
        vals = [vals[i * c:(i + 1) * c] for i in range(n)]
    return {"type": typ, "components": c, "values": vals}


def read_vtu(path):
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        raise SystemExit(f"VTK reader error {r.GetErrorCode()} on {path}")
    g = r.GetOutput()
    if g is None:
        raise SystemExit(f"VTK read nothing from {path}")
    pts = g.GetPoints()
    out = {
        "vtk_version": vtkVersion.GetVTKVersion(),
        "points": [list(pts.GetPoint(i)) for i in range(g.GetNumberOfPoints())] if pts else [],
        "points_type": pts.GetData().GetDataTypeAsString() if pts else None,
        "cell_types": [g.GetCellType(i) for i in range(g.GetNumberOfCells())],
        "cells": [[g.GetCell(i).GetPointId(k) for k in range(g.GetCell(i).GetNumberOfPoints())]
                  for i in range(g.GetNumberOfCells())],
        "arrays": {},
    }
    pd = g.GetPointData()
    for k in range(pd.GetNumberOfArrays()):
        a = pd.GetAbstractArray(k)
        out["arrays"][a.GetName()] = dump_array(a)
    return out


def read_pvd(path):
    root = ET.parse(path).getroot()
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        raise SystemExit("not a VTK collection")
    datasets = [{"timestep": float(d.get("timestep")), "file": d.get("file")}
                for d in root.find("Collection").findall("DataSet")]
    # pip's VTK has no .pvd reader (vtkPVDReader is ParaView's): resolve every file against
    # the collection's folder, as ParaView does, and read it with VTK's XML reader
    base = os.path.dirname(os.path.abspath(path))
    out = {"datasets": datasets,
           "vtk_points": [len(read_vtu(os.path.join(base, d["file"]))["points"])
                          for d in datasets]}
    return out


if __name__ == "__main__":
    kind, path = sys.argv[1], sys.argv[2]
    json.dump(read_vtu(path) if kind == "vtu" else read_pvd(path), sys.stdout)
