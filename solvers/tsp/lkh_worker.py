"""LKH-3 in slices, in a child process that the parent can stop at a wall-clock deadline.

Run as ``python lkh_worker.py JOB_DIR`` by :mod:`orderbench.solvers.tsp.lkh`; it imports
only the standard library and elkai (a fast start, no orderbench import).  ``JOB_DIR``
holds ``problem.tsp`` (the TSPLIB text) and ``job.json`` (see :func:`main`).

Why a child process and slices: LKH checks its ``TIME_LIMIT`` only between trials and on
its own clock, the process's CPU time (``clock()`` in elkai's build), which on a loaded
machine runs slower than the wall clock by a factor that changes while LKH runs; its
preprocessing (the subgradient ascent: about 1.6 CPU s at n = 1000) cannot be interrupted,
and elkai holds the GIL.  So the parent cannot stop LKH from inside its own process, and
one LKH call cannot be sized to end at a wall-clock time.  Here LKH runs in *slices*,
each one elkai call with a short ``TIME_LIMIT``: the first writes LKH's node penalties to
a ``PI_FILE`` (the ascent's result), later ones read them back (skipping the ascent) and
start from the best tour so far (``INITIAL_TOUR_FILE``), so a slice continues the search
where the last one ended at the cost of reading the problem and building the candidate
sets again (about 0.1-0.3 CPU s at n = 1000).  The first slice is the preprocessing and
one trial (``MAX_TRIALS = 1``), so that a tour exists as early as possible.  After every slice the tour is written to
``best.tour`` (atomically: a temporary file, then ``os.replace``).  The parent kills this
process at its deadline and returns the last tour written, so a slice that runs past the
deadline costs only its own improvement.  Slices are sized by the CPU share each one got
(CPU seconds over wall seconds of the previous slice): each aims to end halfway to the
deadline until the rest is short, then the last aims at the deadline.  A slice that ends
before its limit has run all its trials (LKH's default ``MAX_TRIALS``, the dimension),
and the run ends there, as one LKH run would.

elkai keeps LKH's file parameters between calls in one process (a call after one with
``INITIAL_TOUR_FILE`` reads that file again, and fails once it is gone): one more reason
to run the slices in a process of their own, which ends with the solve.
"""

import sys

if __name__ == "__main__":
    # Run as a script: this file's folder (solvers/tsp) must not shadow elkai.
    sys.path.pop(0)

import json  # noqa: E402
import os  # noqa: E402
import time  # noqa: E402

#: Share of the time left that a slice aims at while more slices follow.
SLICE_SHARE = 0.5
#: Share of the time left that the last slice aims at (the parent kills at the deadline).
LAST_SLICE_SHARE = 0.85
#: A slice is the last when half the time left is shorter than this many slice overheads.
LAST_SLICE_OVERHEADS = 3.0
#: Least LKH search time of a slice that starts from a tour (LKH returns no tour at a
#: TIME_LIMIT of 0, and one trial at n = 1000 takes a few ms).
MIN_SLICE_SEARCH_S = 0.05


def lkh_seed(seed, slice_index):
    """LKH's SEED of a slice: LKH treats 0 as "seed from the clock", so every seed maps to
    1..2^31-1."""
    return (int(seed) + int(slice_index)) % 2_147_483_647 + 1


def write_tour(path, tour):
    """Write ``tour`` (1-based node numbers) atomically as one line, and as LKH's tour file."""
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(" ".join(map(str, tour)) + "\n")
    os.replace(tmp, path)


def write_lkh_tour(path, tour):
    with open(path, "w") as f:
        f.write(f"TYPE : TOUR\nDIMENSION : {len(tour)}\nTOUR_SECTION\n")
        f.write("\n".join(map(str, tour)))
        f.write("\n-1\nEOF\n")


def slice_search_s(remaining_s, cpu_share, overhead_cpu_s, only=False):
    """LKH CPU seconds of the next slice, and whether it is the last (module docstring);
    ``only``: the one slice of a run with a trial budget."""
    overhead_wall_s = overhead_cpu_s / cpu_share
    last = only or SLICE_SHARE * remaining_s < LAST_SLICE_OVERHEADS * overhead_wall_s
    share = LAST_SLICE_SHARE if last else SLICE_SHARE
    return cpu_share * share * remaining_s - overhead_cpu_s, last


def main(job_dir):
    """Run the job of ``job_dir``: ``job.json`` holds ``params`` (LKH's parameter lines
    without ``TIME_LIMIT``, ``SEED``, the file names), ``seed``, ``deadline`` (on
    ``time.monotonic``), ``dimension``, ``cpu_share`` (the parent's estimate),
    ``preprocess_cpu_s`` (the estimated overhead of the first slice: reading, ascent,
    candidates), ``slice_overhead_cpu_s`` (the estimated overhead of a later slice, until
    one is measured), ``first_search_s`` (least search of the first slice) and
    ``max_trials`` (one slice of that many trials, or null)."""
    from elkai import _elkai

    with open(os.path.join(job_dir, "job.json")) as f:
        job = json.load(f)
    with open(os.path.join(job_dir, "problem.tsp")) as f:
        problem = f.read()
    pi_file = os.path.join(job_dir, "lkh.pi")
    tour_file = os.path.join(job_dir, "initial.tour")
    best_file = os.path.join(job_dir, "best.tour")
    dimension = int(job["dimension"])
    deadline = float(job["deadline"])
    cpu_share = float(job["cpu_share"])
    overhead_cpu_s = float(job["preprocess_cpu_s"])
    seed = int(job["seed"])
    k = 0
    while True:
        remaining = deadline - time.monotonic()
        search_s, last = slice_search_s(remaining, cpu_share, overhead_cpu_s,
                                        only=job["max_trials"] is not None)
        least = float(job["first_search_s"]) if k == 0 else MIN_SLICE_SEARCH_S
        if k > 0 and search_s < least:
            return  # no slice fits any more: the parent returns the best tour written
        lines = [job["params"].rstrip("\n"),
                 f"SEED = {lkh_seed(seed, k)}",
                 f"TIME_LIMIT = {max(search_s, least):.3f}",
                 f"PI_FILE = {pi_file}"]
        if job["max_trials"] is not None:
            lines.append(f"MAX_TRIALS = {int(job['max_trials'])}")
        elif k == 0:
            # The first slice is the preprocessing and one trial: a tour as early as
            # possible, and the CPU share measured before the time is planned further.
            lines.append("MAX_TRIALS = 1")
        if k > 0:
            lines.append(f"INITIAL_TOUR_FILE = {tour_file}")
        cpu0, wall0 = time.process_time(), time.monotonic()
        tour = list(_elkai.solve_problem("\n".join(lines) + "\n", problem))
        cpu, wall = time.process_time() - cpu0, time.monotonic() - wall0
        whole = sorted(tour) == list(range(1, dimension + 1))
        with open(os.path.join(job_dir, "slices.jsonl"), "a") as f:
            f.write(json.dumps({"slice": k, "search_s": round(max(search_s, least), 4),
                                "cpu_s": round(cpu, 4), "wall_s": round(wall, 4),
                                "tour": whole}) + "\n")
        if whole:
            write_lkh_tour(tour_file, tour)
            write_tour(best_file, tour)
        elif k == 0:
            return  # no tour from the first slice (limit shorter than building one)
        if wall > 0.05:
            cpu_share = min(max(cpu / wall, 0.05), 1.0)
        if k == 0:
            overhead_cpu_s = float(job["slice_overhead_cpu_s"])
        elif cpu > max(search_s, least):
            # What a slice costs besides its search (it ran to its limit; a slice that
            # ran out of trials first says nothing): reading the problem and the
            # penalties, building the candidate sets, the trial that crossed the limit.
            overhead_cpu_s = cpu - max(search_s, least)
        first = k == 0
        k += 1
        if job["max_trials"] is not None or (not first and (last or cpu < search_s)):
            # A trial budget's one slice; the last slice; or one that used up its trials
            # (LKH's default MAX_TRIALS, the dimension) before its limit: LKH's run
            # would end there too.  (The first slice is one trial, never the last.)
            return


if __name__ == "__main__":
    main(sys.argv[1])
