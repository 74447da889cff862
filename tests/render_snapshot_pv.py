"""Headless ParaView render of a polydem snapshot series, run by pvpython or pvbatch (not plain
python3): pvbatch --force-offscreen-rendering tests/render_snapshot_pv.py DIR OUT.png

Opens DIR/polydem.xmf with ParaView's XDMF reader, as a user would in the GUI, checks that it is
a time series with a per-point radius, draws every particle as a sphere glyph of its own radius
(coloured by radius) at the last time step, saves OUT.png and checks the picture: a readable PNG
of the requested size, not a blank single-colour image, with the particles covering a plausible
part of it.  Exit 0 = pass, 1 = fail, 77 = ParaView's Python modules missing (CTest: skipped).
tests/check_pvpython.sh finds the interpreter and runs this.
"""
import os
import sys

try:
    from paraview.simple import (ColorBy, Delete, Glyph, GetActiveViewOrCreate, GetAnimationScene, Render,
                                 ResetCamera, SaveScreenshot, Show, XDMFReader)
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOImage import vtkPNGReader
    import numpy as np
except ImportError as missing:
    print(f"render_snapshot_pv.py: {missing}: install Debian's python3-paraview", file=sys.stderr)
    sys.exit(77)

WIDTH, HEIGHT = 640, 480
BACKGROUND = [1.0, 1.0, 1.0]


def fail(message):
    print(f"render_snapshot_pv.py: FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def main(series_dir, png):
    xmf = os.path.join(series_dir, "polydem.xmf")
    if not os.path.exists(xmf):
        fail(f"{xmf} does not exist")
    reader = XDMFReader(FileNames=[xmf])
    reader.UpdatePipeline()
    times = list(reader.TimestepValues or [])
    if len(times) < 2:
        fail(f"{xmf}: expected a temporal collection, got time steps {times}")
    last = times[-1]
    GetAnimationScene().UpdateAnimationUsingDataTimeSteps()
    reader.UpdatePipeline(last)
    info = reader.GetDataInformation()
    n = info.GetNumberOfPoints()
    if n <= 0:
        fail(f"{xmf}: no points at t = {last}")
    if "radius" not in reader.PointData.keys():
        fail(f"{xmf}: no point attribute 'radius' (has {list(reader.PointData.keys())})")
    r_min, r_max = reader.PointData["radius"].GetRange()
    if not 0.0 < r_min <= r_max:
        fail(f"radius range [{r_min}, {r_max}]")
    point_bounds = info.GetBounds()

    # A sphere glyph has radius 0.5 (diameter 1): scaling by 2 * radius gives each particle its size.
    glyph = Glyph(Input=reader, GlyphType="Sphere")
    glyph.OrientationArray = ["POINTS", "No orientation array"]
    glyph.ScaleArray = ["POINTS", "radius"]
    glyph.ScaleFactor = 2.0
    glyph.GlyphMode = "All Points"
    glyph.GlyphType.ThetaResolution = 16
    glyph.GlyphType.PhiResolution = 12
    glyph.UpdatePipeline(last)
    glyph_info = glyph.GetDataInformation()
    if glyph_info.GetNumberOfPoints() < n * 10:
        fail(f"{glyph_info.GetNumberOfPoints()} glyph points for {n} particles")
    # The spheres reach past the centres by at least r_min and at most r_max on every side.
    gb = glyph_info.GetBounds()
    tol = 1e-6 * max(point_bounds[1] - point_bounds[0], r_max)
    for axis in range(3):
        lo, hi = point_bounds[2 * axis], point_bounds[2 * axis + 1]
        g_lo, g_hi = gb[2 * axis], gb[2 * axis + 1]
        if not (lo - r_max - tol <= g_lo <= lo - r_min + tol and hi + r_min - tol <= g_hi <= hi + r_max + tol):
            fail(f"axis {axis}: glyph bounds [{g_lo}, {g_hi}] for centres in [{lo}, {hi}] and radii in "
                 f"[{r_min}, {r_max}]: the spheres are not scaled by the radius")

    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [WIDTH, HEIGHT]
    view.ViewTime = last
    view.OrientationAxesVisibility = 0
    try:  # ParaView >= 5.10 keeps the background in a palette unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    view.Background = BACKGROUND
    display = Show(glyph, view)
    ColorBy(display, ("POINTS", "radius"))
    display.RescaleTransferFunctionToDataRange(True, False)
    view.CameraPosition = [1.0, -2.0, 1.2]
    view.CameraFocalPoint = [0.0, 0.0, 0.0]
    view.CameraViewUp = [0.0, 0.0, 1.0]
    ResetCamera(view)
    Render(view)
    SaveScreenshot(png, view, ImageResolution=[WIDTH, HEIGHT])
    # Tear the view down here: left to the interpreter's exit, the X render window goes after its
    # GLX context and Xlib aborts the process with GLXBadContext (exit 1) under Xvfb.
    Delete(display)
    Delete(view)
    del display, view

    if not os.path.exists(png) or os.path.getsize(png) == 0:
        fail(f"{png} was not written or is empty")
    with open(png, "rb") as f:
        if f.read(8) != b"\x89PNG\r\n\x1a\n":
            fail(f"{png} is not a PNG")
    image = vtkPNGReader()
    image.SetFileName(png)
    image.Update()
    data = image.GetOutput()
    w, h, _ = data.GetDimensions()
    if (w, h) != (WIDTH, HEIGHT):
        fail(f"{png} is {w}x{h}, expected {WIDTH}x{HEIGHT}")
    pixels = vtk_to_numpy(data.GetPointData().GetScalars())[:, :3].astype(np.int64)
    packed = (pixels[:, 0] << 16) | (pixels[:, 1] << 8) | pixels[:, 2]
    colours = np.unique(packed).size
    background = np.all(pixels == np.round(255 * np.asarray(BACKGROUND)).astype(np.int64), axis=1)
    covered = 1.0 - background.mean()
    print(f"render_snapshot_pv.py: {xmf}: {len(times)} time steps, {n} particles at t = {last:g} s, "
          f"radius {r_min:.3g}..{r_max:.3g} m; {png}: {w}x{h}, {colours} distinct colours, "
          f"{100 * covered:.1f} % of pixels not background")
    if colours < 16:
        fail(f"{png} has {colours} distinct colours: a blank or flat image")
    if not 0.02 <= covered <= 0.98:
        fail(f"{png}: the particles cover {100 * covered:.1f} % of the image")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
