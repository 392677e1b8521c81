"""Opens a `sable run` output directory in ParaView (pvpython) the way the docs tell users to, and checks it.

    sable run examples/periodic-bed.toml --out /tmp/pb
    xvfb-run -a pvpython bench/paraview_check.py /tmp/pb [--screenshots DIR]

Checks that particles.pvd loads at its last time with the arrays sable writes (every id once: a run shared
among MPI ranks writes pieces gathered by a .pvtp), that the particle recipe
printed by `sable run` (Point Gaussian, Shader Preset "Sphere", Gaussian Radius 1, "Scale By Array" on with
radius, "Use Scale Function" off) exists as properties of this ParaView, that contacts.pvd (with
contact_network) loads as lines with their cell data, and that every cg_<name>.pvd of a [[coarse_grain]] loads as image data with its dimensions and fields. With --screenshots, renders the
particles and a vertical slice of each 3D grid's pressure (needs a display: xvfb-run). Exit status 1 on
any failure. ParaView is not a dependency of sable: this is run by hand (Debian: apt-get install paraview
xvfb).
"""

import glob
import os
import sys

from paraview import servermanager as sm
from paraview.simple import GetActiveViewOrCreate, PVDReader, ColorBy, Hide, ResetCamera, SaveScreenshot, Show, Slice


def last_time(reader):
    times = reader.TimestepValues
    return max(times) if hasattr(times, "__len__") and len(times) else (times or 0.0)


def arrays(data):
    pd = data.GetPointData()
    return {pd.GetArray(k).GetName(): pd.GetArray(k).GetNumberOfComponents() for k in range(pd.GetNumberOfArrays())}


def main():
    out = sys.argv[1]
    shots = sys.argv[sys.argv.index("--screenshots") + 1] if "--screenshots" in sys.argv else None
    failures = []
    particles = PVDReader(FileName=os.path.join(out, "particles.pvd"))
    t = last_time(particles)
    particles.UpdatePipeline(t)
    data = sm.Fetch(particles)
    have = arrays(data)
    print(f"particles.pvd: {len(particles.TimestepValues)} times, last {t}, {data.GetNumberOfPoints()} points, {have}")
    want = {"radius": 1, "velocity": 3, "angular_velocity": 3, "force": 3, "material": 1, "id": 1}
    for name, comps in want.items():
        if have.get(name) != comps:
            failures.append(f"particles: array {name} with {comps} components missing")
    # Every particle once (a run written in pieces per rank too), and the contact forces written.
    n = data.GetNumberOfPoints()
    if have.get("id") == 1 and have.get("force") == 3:
        ids = data.GetPointData().GetArray("id")
        distinct = len({int(ids.GetValue(i)) for i in range(n)})
        force = data.GetPointData().GetArray("force")
        biggest = max((sum(force.GetComponent(i, k) ** 2 for k in range(3)) ** 0.5 for i in range(n)), default=0.0)
        print(f"particles: {distinct} distinct ids, largest contact force {biggest:.4e} N")
        if distinct != n:
            failures.append(f"particles: {n} points but {distinct} distinct ids")
    view = GetActiveViewOrCreate("RenderView")
    shown = Show(particles, view)
    shown.SetRepresentationType("Point Gaussian")
    shown.ShaderPreset = "Sphere"
    shown.GaussianRadius = 1.0
    shown.ScaleByArray = 1
    shown.SetScaleArray = ["POINTS", "radius"]
    shown.UseScaleFunction = 0
    print("particle recipe: the properties exist and are set")
    if shots:
        ColorBy(shown, ("POINTS", "velocity", "Magnitude"))
        view.ViewSize = [800, 600]
        view.ViewTime = t
        ResetCamera()
        SaveScreenshot(os.path.join(shots, "particles.png"), view)
    Hide(particles, view)
    contacts = os.path.join(out, "contacts.pvd")
    if os.path.exists(contacts):
        reader = PVDReader(FileName=contacts)
        t = last_time(reader)
        reader.UpdatePipeline(t)
        data = sm.Fetch(reader)
        cd = data.GetCellData()
        have = {cd.GetArray(k).GetName(): cd.GetArray(k).GetNumberOfComponents() for k in range(cd.GetNumberOfArrays())}
        print(f"contacts.pvd: {len(reader.TimestepValues)} times, last {t}, {data.GetNumberOfLines()} lines, {have}")
        for name, comps in {"force": 3, "normal_force": 1, "tangential_force": 1, "overlap": 1, "id_i": 1, "id_j": 1}.items():
            if have.get(name) != comps:
                failures.append(f"contacts: cell array {name} with {comps} components missing")
        if data.GetNumberOfLines() == 0:
            failures.append("contacts: no line at the last time")
    for pvd in sorted(glob.glob(os.path.join(out, "cg_*.pvd"))):
        reader = PVDReader(FileName=pvd)
        t = last_time(reader)
        reader.UpdatePipeline(t)
        data = sm.Fetch(reader)
        have = arrays(data)
        dims = data.GetDimensions()
        print(f"{os.path.basename(pvd)}: {len(reader.TimestepValues)} times, last {t}, dimensions {dims}, {have}")
        for name, comps in {"density": 1, "solid_fraction": 1, "velocity": 3, "stress": 9, "pressure": 1}.items():
            if have.get(name) != comps:
                failures.append(f"{pvd}: array {name} with {comps} components missing")
        if shots and min(dims) > 1:
            cut = Slice(Input=reader)
            cut.SliceType.Normal = [0, 1, 0]
            cut.SliceType.Origin = list(data.GetCenter())
            view.ViewTime = t
            cut.UpdatePipeline(t)
            s = Show(cut, view)
            ColorBy(s, ("POINTS", "pressure"))
            s.RescaleTransferFunctionToDataRange(False, True)
            s.SetScalarBarVisibility(view, True)
            c = data.GetCenter()
            view.CameraPosition = [c[0], c[1] - 10 * (data.GetBounds()[5] - data.GetBounds()[4]), c[2]]
            view.CameraFocalPoint = list(c)
            view.CameraViewUp = [0, 0, 1]
            ResetCamera()
            name = os.path.basename(pvd)[:-4]
            SaveScreenshot(os.path.join(shots, f"{name}_pressure.png"), view)
            Hide(cut, view)
    for f in failures:
        print("FAILED:", f)
    print("all checks passed" if not failures else f"{len(failures)} checks failed")
    sys.stdout.flush()
    # Without a teardown: under xvfb, ParaView's exit can fail on the GL context after the work is done.
    os._exit(1 if failures else 0)


main()
