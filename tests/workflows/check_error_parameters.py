#!/usr/bin/env python3
"""Every parameter path a library error names is a declared entry of some workflow.

A library error (InvalidParameter, require_in_range, a NameTable parse, derived_from) names the
parameter "section/key" so that the workflow can say where the value was set; a path that no
workflow declares makes that origin "[set at default]" and sends the user looking for an entry
that does not exist. This collects every string literal of the form a/b[/c...] from the
libraries' sources (randomfields, homogenization, peridynamics, workflows/*/src) and every path
the workflows declare (their --print-parameters json), and fails listing the literals that match
no declared path. "*/key" matches any section's key. A library argument that is no parameter
(the caller computes it) is named as such, e.g. "voronoi_polycrystal(grains)", not as a path.
  check_error_parameters.py BIN_DIR SOURCE_DIR
"""
import json
import pathlib
import re
import subprocess
import sys

WORKFLOWS = ["random_fields", "bounds_convergence", "permeability_bounds", "finite_strain_bounds",
             "pipeline", "impact", "uncorrelated_heterogeneity", "density_random_field",
             "timestep_stability"]
# a path: sections and a key of two or more characters each ("m/s" is a unit, not a path)
LITERAL = re.compile(r'"((?:\*|[a-z_0-9]{2,})(?:/[a-z_0-9]{2,})+)"')


def declared(bin_dir):
    paths = set()
    for w in WORKFLOWS:
        out = subprocess.run([str(bin_dir / w), "--print-parameters", "json"], check=True,
                             capture_output=True, text=True).stdout
        def walk(d, prefix):
            for k, v in d.items():
                if isinstance(v, dict):
                    walk(v, prefix + k + "/")
                else:
                    paths.add(prefix + k)
        walk(json.loads(out), "")
    return paths


def named_in_errors(src):
    found = {}
    roots = [src / "randomfields", src / "homogenization", src / "peridynamics"]
    roots += sorted((src / "workflows").glob("*/src"))
    for root in roots:
        for f in sorted(root.rglob("*")):
            if f.suffix not in (".cc", ".h", ".inc"):
                continue
            text = f.read_text()
            for m in LITERAL.finditer(text):
                line = text.count("\n", 0, m.start()) + 1
                # only literals in or near an error's construction (the statement they sit in)
                # (a statement ends with a ';' at the end of its line: strings hold ';' too)
                start = max(text.rfind(";\n", 0, m.start()), text.rfind("{\n", 0, m.start())) + 1
                end = text.find(";\n", m.end())
                stmt = text[start:end if end > 0 else len(text)]
                if not re.search(r'InvalidParameter|require_in_range|parse\(|_from_string|'
                                 r'derived_from|renamed|parameter', stmt):
                    continue
                # a derived value (a time step) is named as what it is; the parameters it
                # follows from, listed in derived_from, are what must be declared
                d = stmt.find("derived_from")
                if d >= 0 and start + d > m.start():
                    continue
                found.setdefault(m.group(1), []).append(f"{f.relative_to(src)}:{line}")
    return found


def main():
    bin_dir, src = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    ok = declared(bin_dir)
    keys = {p.split("/")[-1] for p in ok}
    named = named_in_errors(src)
    missing = []
    for p, where in sorted(named.items()):
        if p.startswith("*/"):
            if p[2:] not in keys:
                missing.append((p, where))
        elif p not in ok:
            missing.append((p, where))
    print(f"{len(named)} parameter paths named in library errors, {len(ok)} declared")
    for p, where in missing:
        print(f"FAIL: '{p}' is declared by no workflow (named at {', '.join(where[:3])})")
    if not missing:
        print("every parameter path named in a library error is declared: ok")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
