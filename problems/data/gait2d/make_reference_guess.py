"""Writes reference_guess.csv: the coordinates of referenceCoordinates.sto (lumbar dropped,
it is locked in problems/models/gait2d.toml) and their speeds by central differences
(numpy.gradient, second order at the ends). Used as the initial guess of
problems/gait2d_track.toml. Run from this folder: python3 make_reference_guess.py"""
import numpy as np

with open("referenceCoordinates.sto") as f:
    lines = f.read().splitlines()
start = [l.strip() for l in lines].index("endheader") + 1
labels = lines[start].rstrip().split("\t")
data = np.array([[float(v) for v in l.split("\t")] for l in lines[start + 1:] if l.strip()])
t = data[:, 0]
names, cols = [], []
for j, lab in enumerate(labels[1:], start=1):
    q = lab.split("/")[-2]
    if q == "lumbar":
        continue
    names += [q, q + "_dot"]
    cols += [data[:, j], np.gradient(data[:, j], t, edge_order=2)]
with open("reference_guess.csv", "w") as f:
    f.write(",".join(["time"] + names) + "\n")
    for k in range(len(t)):
        f.write(",".join(["%.9g" % t[k]] + ["%.9g" % c[k] for c in cols]) + "\n")
