#!/usr/bin/env python3
"""Fuzz-style input test (hardening issue): every workflow gets, for each of its numeric and
list parameters (discovered from --help), a table of bad values. Each attempt must end in one of

  rejected  exit code 1, one clear 'error:' line that names the parameter, no output files under
            final names (parameters.prm and the folder lock are allowed), or
  accepted  the value is legal: the run starts (it is stopped at its first progress line);

never in a crash (signal, abort, uncaught exception, sanitizer report, deal.II stack trace) or a
message that names nothing. Writes a table of counts per workflow and value kind to
WORK/fuzz_table.md and lists every failure in full.

Usage: fuzz_parameters.py BIN_DIR WORK_DIR [--kinds k1,k2] [--run-seconds S] [workflow ...]
  --kinds: only these value kinds (ctest runs huge,duplicate,special to fit the CI budget;
  without it every kind is tried; "special" is the set of non-numeric inputs: empty keys,
  included non-parameter files, JSON shapes, huge thread counts, shell metacharacters in file
  parameters)
  --run-seconds: how long a run may go without a progress line before it is stopped (default 10;
  an accepted run is stopped at its first progress line, after every input check)
"""
import concurrent.futures as cf
import os
import re
import shutil
import subprocess
import sys
import threading

BIN, WORK = sys.argv[1], sys.argv[2]
ARGS = sys.argv[3:]
KINDS = None
RUN_SECONDS = 10  # a run with no progress line is stopped after this long (--run-seconds)
while ARGS[:1] in (["--kinds"], ["--run-seconds"]):
    if ARGS[0] == "--kinds":
        KINDS = set(ARGS[1].split(","))
    else:
        RUN_SECONDS = float(ARGS[1])
    ARGS = ARGS[2:]
WORKFLOWS = ARGS or ["random_fields", "impact", "bounds_convergence",
                             "uncorrelated_heterogeneity", "density_random_field",
                             "timestep_stability", "pipeline"]
# value kinds tried on every numeric entry; lists also get a duplicate and an empty entry
NUMERIC = {"negative": "-1", "nan": "nan", "inf": "inf", "huge": "1e308", "empty": "",
           "text": "abc"}
ALLOWED_FILES = {"parameters.prm", ".periscale.lock"}
CRASH = re.compile(r"terminate called|Segmentation|Aborted|bad_alloc|AddressSanitizer|"
                   r"runtime error:|Stacktrace|core dumped|free\(\)|double free")


def help_entries(workflow):
    """(path, default) of every entry that --help lists."""
    out = subprocess.run([os.path.join(BIN, workflow), "--help"], capture_output=True,
                         text=True, timeout=60).stdout
    stack, found = [], []
    for line in out.splitlines():
        t = line.strip()
        if t.startswith("subsection "):
            stack.append(t[len("subsection "):])
        elif t == "end":
            stack.pop()
        elif t.startswith("set ") and "=" in t:
            key, default = (x.strip() for x in t[4:].split("=", 1))
            found.append(("/".join(stack + [key]), default))
    return found


def entries(workflow):
    """(path, default, is_list) of every entry whose default is a number or a number list."""
    found = []
    for path, default in help_entries(workflow):
        if path.startswith("debug/"):
            continue  # testing hooks (SIGKILL after N steps)
        items = [x.strip() for x in default.split(",")] if default else []
        if items and all(re.fullmatch(r"[-+]?[0-9.]+(e[-+]?[0-9]+)?", x) for x in items):
            found.append((path, default, len(items) > 1 or "," in default))
    return found


def attempt(workflow, path, kind, value, k, args=None, expect=None, forbid=None):
    """args: the command's arguments instead of --set path=value; expect: a text the error must
    hold instead of the parameter's name; forbid: a text the error must not hold."""
    out = os.path.join(WORK, f"{workflow}_{k}")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [os.path.join(BIN, workflow)] + (args or ["--set", f"{path}={value}"]) + ["--output", out]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    # The run has started once it prints its first progress line ("[workflow] ..."): every
    # workflow checks all its input before that line. It is stopped then, or at RUN_SECONDS if
    # no line came (a start slower than that is counted as accepted, as a legal value).
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env=env)
    slow = threading.Event()
    timer = threading.Timer(RUN_SECONDS, lambda: (slow.set(), p.kill()))
    timer.start()
    progress = re.compile(rf"\[({re.escape(workflow)}|windows)[\] ]")  # not MPI's "[host:pid]"
    lines, started = [], False
    for line in p.stderr:
        if progress.match(line):
            started = True
            p.kill()
            break
        lines.append(line)
    p.stderr.close()
    p.wait()
    timer.cancel()
    if started or slow.is_set():
        shutil.rmtree(out, ignore_errors=True)
        return ("accepted", workflow, path, kind, value,
                "" if started else f"no progress line in {RUN_SECONDS:g} s")
    err = "".join(lines).strip()
    last = err.splitlines()[-1] if err else ""
    files = set(os.listdir(out)) if os.path.isdir(out) else set()
    shutil.rmtree(out, ignore_errors=True)
    if p.returncode == 0:
        return ("accepted", workflow, path, kind, value, "")
    key = path.split("/")[-1]
    problems = []
    if p.returncode != 1:
        problems.append(f"exit code {p.returncode}")
    if CRASH.search(err):
        problems.append("crash output")
    if not last.startswith(f"{workflow}: error:"):
        problems.append("no one-line error")
    elif (expect or key) not in last:
        problems.append(f"error does not say {expect or key!r}")
    if forbid and forbid in err:
        problems.append(f"error shows {forbid!r}")
    extra = files - ALLOWED_FILES
    if extra:
        problems.append(f"files under final names: {sorted(extra)}")
    if problems:
        return ("FAIL", workflow, path, kind, value, "; ".join(problems) + " | " + err[-400:])
    return ("rejected", workflow, path, kind, value, "")


def file_entries(workflow):
    """Paths of the entries whose key names a file (hdf5_file, reference_file, ...)."""
    return [p for p, _ in help_entries(workflow) if "file" in p.split("/")[-1]]


METACHARS = "x'$(touch PWNED)'`touch PWNED`\"$(touch PWNED)\" y.h5"


def special_jobs(wf, k):
    """Input kinds beyond numeric values (hardening, second pass): empty keys, included files
    that are not parameter files, JSON shapes that fit no entry, huge thread counts, shell
    metacharacters in file parameters. Each: (workflow, path, kind, value, k, args, expect,
    forbid)."""
    def write(name, text):
        f = os.path.join(WORK, name)
        with open(f, "w") as o:
            o.write(text)
        return f
    inc_passwd = write("inc_passwd.prm", "include /etc/passwd\n")
    inc_binary = write("inc_binary.prm", "include /bin/sh\n")
    top_array = write("top_array.json", "[1, 2]\n")
    nested = write("nested.json", '{"a": {"b": [[1]]}}\n')
    jobs = [
        ("-", "empty_key", "=5", ["--set", "=5"], "the key is empty", None),
        ("-", "empty_key", "//=5", ["--set", "//=5"], "the key is empty", None),
        ("-", "empty_key", "a//b=1", ["--set", "discretization//spacing=1"], "the key is empty", None),
        ("-", "include", "/etc/passwd", [inc_passwd], "not a parameter file", "root:"),
        ("-", "include", "/bin/sh", [inc_binary], "not a parameter file", None),
        ("-", "json_shape", "[1, 2]", [top_array], "at the top level", None),
        ("-", "json_shape", "[[1]]", [nested], "nested JSON array", None),
    ]
    if any(p == "solver/threads" for p, _, _ in entries(wf)):
        for n in ("100000", "20000"):
            jobs.append(("solver/threads", "huge_threads", n, ["--set", f"solver/threads={n}"],
                         "threads", None))
    for p in file_entries(wf):
        jobs.append((p, "metachar_path", METACHARS, ["--set", f"{p}={METACHARS}"], None, None))
    out = []
    for path, kind, value, args, expect, forbid in jobs:
        out.append((wf, path, kind, value, k, args, expect, forbid))
        k += 1
    return out, k


# The study workflows share run_study and its parameter reading: with --kinds (the CI budget),
# an entry (path and default) that one of them already had is not tried again in the next, and
# the App-level special inputs only in the first; without --kinds every entry of every
# workflow is tried.
STUDIES = ("uncorrelated_heterogeneity", "density_random_field", "timestep_stability", "pipeline")


def main():
    os.makedirs(WORK, exist_ok=True)
    jobs, k = [], 0
    seen_in_studies = set()
    for wf in WORKFLOWS:
        for path, default, is_list in entries(wf):
            if KINDS is not None and wf in STUDIES:
                if (path, default) in seen_in_studies:
                    continue
                seen_in_studies.add((path, default))
            values = dict(NUMERIC)
            if is_list:
                first = default.split(",")[0].strip()
                values["duplicate"] = f"{first}, {first}"
                values["empty_item"] = f"{first},,{first}"
            for kind, v in values.items():
                if KINDS is not None and kind not in KINDS:
                    continue
                jobs.append((wf, path, kind, v, k))
                k += 1
        if KINDS is None or "special" in KINDS:
            extra, k = special_jobs(wf, k)
            # App-level inputs (empty keys, includes, JSON shapes, thread counts) are read by
            # the same code in every study: tried in the first; file entries in each
            if KINDS is not None and wf in STUDIES and wf != STUDIES[0]:
                extra = [j for j in extra if j[2] == "metachar_path"]
            jobs += extra
    cwd_before = set(os.listdir("."))
    with cf.ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as ex:
        results = list(ex.map(lambda j: attempt(*j), jobs))
    # a shell that ran part of a value would have left a PWNED file
    pwned = [os.path.join(d, f) for d in (".", WORK) for f in os.listdir(d) if "PWNED" in f]
    pwned += [f for f in set(os.listdir(".")) - cwd_before if "PWNED" in f]
    for f in pwned:
        results.append(("FAIL", "-", "-", "metachar_path", f, "a shell ran part of a value"))
    table = {}
    for r in results:
        t = table.setdefault((r[1], r[3]), {"rejected": 0, "accepted": 0, "FAIL": 0})
        t[r[0]] += 1
    lines = ["| workflow | value kind | rejected cleanly | accepted (legal, ran) | failed |",
             "|---|---|---|---|---|"]
    for (wf, kind), t in sorted(table.items()):
        lines.append(f"| {wf} | {kind} | {t['rejected']} | {t['accepted']} | {t['FAIL']} |")
    fails = [r for r in results if r[0] == "FAIL"]
    total = {s: sum(1 for r in results if r[0] == s) for s in ("rejected", "accepted", "FAIL")}
    lines.append(f"\n{len(results)} attempts: {total['rejected']} rejected cleanly, "
                 f"{total['accepted']} accepted, {total['FAIL']} failed")
    for r in fails:
        lines.append(f"- FAIL {r[1]} --set {r[2]}={r[4]!r} ({r[3]}): {r[5]}")
    text = "\n".join(lines) + "\n"
    accepted = [f"- {r[1]} --set {r[2]}={r[4]!r}" + (f" ({r[5]})" if r[5] else "")
                for r in results if r[0] == "accepted"]
    with open(os.path.join(WORK, "fuzz_accepted.md"), "w") as f:
        f.write("values accepted as legal (the run started):\n" + "\n".join(accepted) + "\n")
    with open(os.path.join(WORK, "fuzz_table.md"), "w") as f:
        f.write(text)
    print(text)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
