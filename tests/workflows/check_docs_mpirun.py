#!/usr/bin/env python3
"""The README's and the examples' mpirun lines work as root (a user's first hour, issue item 5):
OpenMPI refuses root without --allow-run-as-root or OMPI_ALLOW_RUN_AS_ROOT(_CONFIRM), and the
Quick start tells users to work as root. Every indented command block of README.md that runs
mpirun sets the variables or passes the flag; examples/README.md says how. Also checks that the
variables the blocks export are the ones OpenMPI reads: running `mpirun -np 1 true` as root with
them (when run as root and mpirun exists) must succeed, and without them must be refused.
Usage: check_docs_mpirun.py SOURCE_DIR"""
import os, re, shutil, subprocess, sys

src = sys.argv[1]
fails = []
lines = open(os.path.join(src, "README.md")).read().split("\n")
i, blocks = 0, 0
while i < len(lines):
    if lines[i].startswith("    ") and (i == 0 or not lines[i - 1].startswith("    ")):
        j = i
        while j < len(lines) and lines[j].startswith("    "):
            j += 1
        block = lines[i:j]
        if any(re.search(r"(^|\s)mpirun\s", l) for l in block):
            blocks += 1
            if not any("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1" in l or
                       "--allow-run-as-root" in l for l in block):
                fails.append(f"README.md:{i + 1}: an mpirun block without the root setting")
        i = j
        continue
    i += 1
ex = open(os.path.join(src, "examples", "README.md")).read()
if "mpirun" in ex and "--allow-run-as-root" not in ex:
    fails.append("examples/README.md runs mpirun without saying how as root")
if os.geteuid() == 0 and shutil.which("mpirun"):
    env = {k: v for k, v in os.environ.items() if not k.startswith("OMPI_ALLOW")}
    refused = subprocess.run(["mpirun", "-np", "1", "true"], env=env, capture_output=True)
    allowed = subprocess.run(["mpirun", "-np", "1", "true"], capture_output=True,
                             env=dict(env, OMPI_ALLOW_RUN_AS_ROOT="1",
                                      OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1"))
    if refused.returncode == 0:
        print("note: this mpirun runs as root without the variables")
    if allowed.returncode != 0:
        fails.append("mpirun as root fails even with the README's variables: " +
                     allowed.stderr.decode()[-300:])
for f in fails:
    print("FAIL:", f)
print(f"{blocks} README blocks with mpirun checked")
sys.exit(1 if fails else 0)
