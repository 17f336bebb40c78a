#!/usr/bin/python3
"""The file formats, read by the tools DEM users open them with:

    /usr/bin/python3 tests/formats_readers.py path/to/grainflow    (ctest -R formats)

- LAMMPS (lmp) reads trajectory.dump with read_dump in a 2D deck and writes
  the positions and each disk's radius back out: frame by frame they equal
  the JSON snapshots;
- VTK's vtkPolyDataReader and vtkStructuredPointsReader read every .vtk: point
  counts, radius, psi6, velocity and the flow vectors equal the JSON;
- pandas reads every CSV with float_precision="round_trip": the values equal
  the JSON bit for bit;
- ASE reads the trajectory (lammps-dump-text): frame count and positions;
- gzip: a gzip-compressed body decompresses to the plain one, and a client
  that offers no encoding gets the plain body.

Debian's python3-vtk9, python3-pandas and python3-ase import under
/usr/bin/python3 only. A real server on a free port, tiny jobs (about 3 s).
Equality is exact throughout: every number is written with %.17g, and the
JSON holds the shortest text of the same doubles.

Distinct radii: beside the job's own snapshots, two rows are put into its
database as the store writes them (store/job_store.hpp): one of particles x 5
with a radius per disk, and one of particles x 4 as a store written before
the sizes holds, which reads as radius d/2.
"""
import gzip
import io
import json
import os
import re
import sqlite3
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request

import pandas as pd
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOLegacy import vtkPolyDataReader, vtkStructuredPointsReader
import ase.io

JOB = {"particles": 30, "periods_transient": 2, "periods_measure": 16, "snapshot_every": 4, "seed": 3}  # 16: error bars
SWEEP = {"base": {"particles": 20, "periods_transient": 1, "periods_measure": 3, "snapshot_every": 0},
         "gamma": [1.2, 1.8], "seeds": 2}

failures = []


def check(name):
    def run(f):
        try:
            f()
            print("ok  ", name)
        except Exception as e:  # a failed comparison or a reader that refused the file
            failures.append(name)
            print("FAIL", name, "-", repr(e))
        return f
    return run


def expect(cond, what):
    if not cond:
        raise AssertionError(what)


class Server:
    def __init__(self, binary, db):
        self.log = open(db + ".log", "w+")
        self.proc = subprocess.Popen([binary, "serve", "--port", "0", "--db", db, "--workers", "2"],
                                     stdout=subprocess.DEVNULL, stderr=self.log)
        deadline = time.time() + 20
        while time.time() < deadline:
            self.log.seek(0)
            m = re.search(r"serving on (http://[^ ]+)", self.log.read())
            if m:
                self.url = m.group(1)
                break
            time.sleep(0.02)
        else:
            sys.exit("formats: the server did not start")

    def raw(self, path, headers=None):
        req = urllib.request.Request(self.url + path, headers=headers or {})
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.read(), r.headers

    def get(self, path):
        return json.loads(self.raw(path)[0])

    def post(self, path, body):
        req = urllib.request.Request(self.url + path, data=json.dumps(body).encode(),
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=30) as r:
            return json.loads(r.read())

    def wait(self, path, seconds=120):
        deadline = time.time() + seconds
        while time.time() < deadline:
            doc = self.get(path)
            if doc["state"] in ("succeeded", "failed", "cancelled"):
                return doc
            time.sleep(0.05)
        sys.exit("formats: " + path + " did not finish")

    def stop(self):
        self.proc.terminate()
        self.proc.wait(timeout=30)
        self.log.close()


def main():
    binary = sys.argv[1]
    tmp = tempfile.TemporaryDirectory(prefix="grainflow-formats-")
    server = Server(binary, os.path.join(tmp.name, "jobs.db"))
    try:
        run_checks(server, tmp.name)
    finally:
        server.stop()
        tmp.cleanup()
    if failures:
        sys.exit("formats: %d failed: %s" % (len(failures), ", ".join(failures)))


SIZED_RADII = [0.4 + 0.025 * i for i in range(JOB["particles"])]  # 0.4 ... 1.125, each its own


def store_sized_rows(db, job_id, like, radius):
    """Snapshot 1's particles as rows 100 (x, y, vx, vy, radius: SIZED_RADII) and 101 (x, y, vx, vy)."""
    n = like["particles"]
    columns = list(zip(like["x"], like["y"], like["vx"], like["vy"]))
    rows = [(100, [v for i, c in enumerate(columns) for v in c + (SIZED_RADII[i],)], 5),
            (101, [v for c in columns for v in c], 4)]
    with sqlite3.connect(db, timeout=30) as con:
        for idx, data, width in rows:
            con.execute("INSERT INTO job_snapshots (job_id, idx, period, time, bottom_y, particles, kind, shape, data)"
                        " VALUES (?, ?, ?, ?, ?, ?, 'sample', ?, ?)",
                        (job_id, idx, like["period"], like["time"], like["bottom_y"], n, "%d,%d" % (n, width),
                         struct.pack("<%dd" % len(data), *data)))


def run_checks(server, tmp):
    job = server.post("/v1/jobs", JOB)
    sweep = server.post("/v1/sweeps", SWEEP)
    base = "/v1/jobs/" + job["id"]
    expect(server.wait(base)["state"] == "succeeded", "the job failed")
    expect(server.wait("/v1/sweeps/" + sweep["id"])["state"] == "succeeded", "the sweep failed")
    params = server.get(base)["params"]
    radius = params["diameter"] / 2
    store_sized_rows(os.path.join(tmp, "jobs.db"), job["id"], server.get(base + "/snapshots/1"), radius)
    listing = server.get(base + "/snapshots")["snapshots"]
    snaps = [server.get(s["href"]) for s in listing]
    expect(len(snaps) == 8, "8 snapshots: the settled bed, periods 0, 4, 8, 12, 16 and the two put in")
    sized, old = snaps[6], snaps[7]
    expect(sized["radius"] == SIZED_RADII[:sized["particles"]], "the stored radii in the JSON")
    expect(old["radius"] == [radius] * old["particles"], "a 4-column row reads as d/2")
    for s in snaps:
        expect(len(s["psi6_local"]) == s["particles"] and all(0 <= q <= 1 + 1e-15 for q in s["psi6_local"]),
               "frame %d: |psi_6,i| in [0, 1] (up to rounding)" % s["index"])
    flow = server.get(base + "/flow")

    def vessel_y(s):
        return [y - s["bottom_y"] for y in s["y"]]

    traj_path = os.path.join(tmp, "trajectory.dump")
    with open(traj_path, "wb") as f:
        f.write(server.raw(base + "/trajectory.dump")[0])

    @check("LAMMPS read_dump reads every frame of trajectory.dump and writes back the JSON positions and radii")
    def lammps():
        # read_dump has no radius field: the radius column is read into the charge q by its name.
        deck = os.path.join(tmp, "in.read")
        with open(deck, "w") as f:
            f.write("units lj\ndimension 2\natom_style charge\nboundary f f p\n"
                    "region box block 0 1 0 1 -0.5 0.5\ncreate_box 1 box\nmass 1 1.0\n")
            for s in snaps:
                n = s["index"]
                f.write(f"read_dump {traj_path} {n} x y vx vy q box yes add keep label q radius\n")
                f.write(f"write_dump all custom {tmp}/back.{n}.dump id x y vx vy q modify sort id format float %.17g\n")
        out = subprocess.run(["lmp", "-in", deck, "-log", "none", "-screen", "none", "-nocite"], cwd=tmp,
                             capture_output=True, text=True, timeout=120)
        expect(out.returncode == 0, "lmp failed: " + out.stdout[-400:] + out.stderr[-400:])
        for s in snaps:
            with open(f"{tmp}/back.{s['index']}.dump") as f:
                lines = f.read().splitlines()
            expect(lines[0] == "ITEM: TIMESTEP" and int(lines[1]) == s["index"], "frame %d: timestep" % s["index"])
            rows = [line.split() for line in lines[lines.index("ITEM: ATOMS id x y vx vy q") + 1:]]
            expect(len(rows) == s["particles"], "frame %d: %d atoms" % (s["index"], len(rows)))
            expect([int(r[0]) for r in rows] == list(range(1, s["particles"] + 1)), "ids 1..N")
            expect([float(r[1]) for r in rows] == s["x"], "frame %d: x" % s["index"])
            expect([float(r[2]) for r in rows] == vessel_y(s), "frame %d: y above the bottom" % s["index"])
            expect([float(r[3]) for r in rows] == s["vx"], "frame %d: vx" % s["index"])
            expect([float(r[4]) for r in rows] == s["vy"], "frame %d: vy" % s["index"])
            expect([float(r[5]) for r in rows] == s["radius"], "frame %d: radius" % s["index"])

    @check("ASE reads trajectory.dump as lammps-dump-text: one frame per snapshot, the JSON positions")
    def ase_frames():
        frames = ase.io.read(traj_path, format="lammps-dump-text", index=":")
        expect(len(frames) == len(snaps), "%d frames" % len(frames))
        for atoms, s in zip(frames, snaps):
            pos = atoms.get_positions()
            expect(list(pos[:, 0]) == s["x"], "frame %d: x" % s["index"])
            expect(list(pos[:, 1]) == vessel_y(s), "frame %d: y" % s["index"])
            expect(not pos[:, 2].any(), "z = 0")

    def vtk_read(reader_class, body):
        path = os.path.join(tmp, "read.vtk")
        with open(path, "wb") as f:
            f.write(body)
        reader = reader_class()
        reader.SetFileName(path)
        reader.Update()
        return reader.GetOutput()

    @check("vtkPolyDataReader reads every snapshot .vtk: points, vertices, radius, psi6 and velocity equal the JSON")
    def vtk_snapshots():
        for s in snaps:
            poly = vtk_read(vtkPolyDataReader, server.raw(base + "/snapshots/%d.vtk" % s["index"])[0])
            n = s["particles"]
            expect(poly.GetNumberOfPoints() == n and poly.GetNumberOfVerts() == n, "frame %d: counts" % s["index"])
            points = vtk_to_numpy(poly.GetPoints().GetData())
            expect(list(points[:, 0]) == s["x"] and list(points[:, 1]) == vessel_y(s), "frame %d: points" % s["index"])
            expect(not points[:, 2].any(), "z = 0")
            radii = vtk_to_numpy(poly.GetPointData().GetArray("radius"))
            expect(list(radii) == s["radius"], "frame %d: radius" % s["index"])
            psi6 = vtk_to_numpy(poly.GetPointData().GetArray("psi6"))
            expect(list(psi6) == s["psi6_local"], "frame %d: psi6" % s["index"])
            v = vtk_to_numpy(poly.GetPointData().GetArray("velocity"))
            expect(list(v[:, 0]) == s["vx"] and list(v[:, 1]) == s["vy"] and not v[:, 2].any(), "velocity")

    @check("vtkStructuredPointsReader reads flow.vtk: grid, cell size as spacing, J equal to the JSON")
    def vtk_flow():
        grid = vtk_read(vtkStructuredPointsReader, server.raw(base + "/flow.vtk")[0])
        d = flow["cell_size"]
        expect(grid.GetDimensions() == (flow["columns"], flow["rows"], 1), "dimensions")
        expect(grid.GetSpacing() == (d, d, d) and grid.GetOrigin() == (d / 2, d / 2, 0.0), "spacing and origin")
        J = grid.GetPointData().GetArray("J")
        expect(grid.GetPointData().GetVectors().GetName() == "J", "J is the vectors")
        Jn = vtk_to_numpy(J)
        expect([tuple(r) for r in Jn] == [(c["jx"], c["jy"], 0.0) for c in flow["cells"]], "J per cell")
        # The summary a ParaView user sees in the Information panel.
        print("     flow.vtk: %d points, dimensions %s, spacing %s, origin %s, array %s: %d tuples x %d components,"
              " |jx| <= %.3g, |jy| <= %.3g" % (grid.GetNumberOfPoints(), grid.GetDimensions(), grid.GetSpacing(),
                                              grid.GetOrigin(), J.GetName(), J.GetNumberOfTuples(),
                                              J.GetNumberOfComponents(), abs(Jn[:, 0]).max(), abs(Jn[:, 1]).max()))

    def csv(path, headers=None):
        return pd.read_csv(io.BytesIO(server.raw(path, headers)[0]), float_precision="round_trip")

    @check("pandas reads every snapshot .csv (and Accept: text/csv) bit for bit equal to the JSON")
    def pandas_snapshots():
        for s in snaps:
            for df in (csv(base + "/snapshots/%d.csv" % s["index"]),
                       csv(base + "/snapshots/%d" % s["index"], {"Accept": "text/csv"})):
                expect(list(df.columns) == ["id", "x", "y", "vx", "vy", "radius", "psi6"], "columns")
                expect(list(df["id"]) == list(range(1, s["particles"] + 1)), "ids")
                for col in ("x", "y", "vx", "vy", "radius"):
                    expect(list(df[col]) == s[col], "frame %d: %s" % (s["index"], col))
                expect(list(df["psi6"]) == s["psi6_local"], "frame %d: psi6" % s["index"])

    @check("pandas reads flow.csv (and Accept: text/csv) bit for bit equal to the JSON cells")
    def pandas_flow():
        for df in (csv(base + "/flow.csv"), csv(base + "/flow", {"Accept": "text/csv"})):
            expect(list(df.columns[:4]) == ["X", "Y", "jx", "jy"], "columns")
            errors = ("jx_stderr", "jy_stderr")  # the job's 16 measured periods give error bars
            expect(list(df.columns[4:]) == list(errors), "error columns " + str(list(df.columns)))
            for col in ("X", "Y", "jx", "jy") + errors:
                expect(list(df[col]) == [c[col] for c in flow["cells"]], col)

    @check("pandas reads the sweep's table.csv: a row per job with its J and R, a mean row per point as in the curves")
    def pandas_sweep():
        df = csv("/v1/sweeps/%s/table.csv" % sweep["id"])
        expect(list(df.columns) == ["kind", "gamma", "seed", "job_id", "state", "J", "R", "J_std", "R_std", "count",
                                    "psi6_settled", "psi6_settled_std"], "columns " + str(list(df.columns)))
        curve = server.get("/v1/sweeps/" + sweep["id"])["curves"][0]
        runs, means = df[df.kind == "run"], df[df.kind == "mean"]
        expect(len(runs) == 4 and len(means) == 2, "4 runs, 2 points")
        for point, (_, mean) in zip(curve["points"], means.iterrows()):
            expect(mean["gamma"] == point["gamma"], "gamma")
            for q in ("J", "R", "psi6_settled"):
                expect(mean[q] == point[q]["mean"] and mean[q + "_std"] == point[q]["std"], q)
                expect(mean["count"] == point[q]["count"], "count")
            rows = runs[runs.gamma == point["gamma"]]
            expect(sorted(rows.job_id) == sorted(point["jobs"]), "the point's jobs")
            for _, row in rows.iterrows():
                result = server.get("/v1/jobs/%s/result" % row["job_id"])
                expect(row["J"] == result["J"] and row["R"] == result["R"], "J and R of " + row["job_id"])
                expect(row["psi6_settled"] == result["psi6_settled"], "psi6_settled of " + row["job_id"])

    @check("pandas reads jobs.csv?state=succeeded: a row per job, parameters and J, R equal to the JSON")
    def pandas_jobs():
        df = csv("/v1/jobs.csv?state=succeeded")
        expect(len(df) == 5, "the job and the sweep's four")
        row = df[df.id == job["id"]].iloc[0]
        result = server.get(base + "/result")
        expect(row["J"] == result["J"] and row["R"] == result["R"] and row["Ybar"] == result["Ybar"], "J, R, Ybar")
        expect(row["psi6_settled"] == result["psi6_settled"] and row["psi6_mean"] == result["psi6_mean"], "psi6")
        for name in ("particles", "gamma", "restitution", "collision_time", "seed"):
            expect(row[name] == params[name], name)

    @check("gzip: a compressed snapshot decompresses to the same bytes; without Accept-Encoding the body is plain")
    def gzip_round_trip():
        for path in (base + "/snapshots/1", base + "/snapshots/1.dump", base + "/trajectory.dump", base + "/flow.csv"):
            plain, plain_headers = server.raw(path)
            packed, packed_headers = server.raw(path, {"Accept-Encoding": "gzip"})
            expect(plain_headers.get("Content-Encoding") is None, path + ": plain without Accept-Encoding")
            expect(packed_headers.get("Content-Encoding") == "gzip", path + ": gzip when offered")
            expect(gzip.decompress(packed) == plain, path + ": same bytes")
            expect(len(packed) < len(plain), path + ": smaller")
        # pandas fetching the URL itself (it offers gzip and decompresses).
        direct = pd.read_csv(server.url + base + "/flow.csv", float_precision="round_trip")
        expect(direct.equals(csv(base + "/flow.csv")), "pandas.read_csv(url)")


if __name__ == "__main__":
    main()
