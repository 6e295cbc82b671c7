#!/usr/bin/env python3
"""Size, RAM, stack and heap figures of the firmware example (docs/firmware.md).

Run by the firmware preset's ctest (`firmware_size`), or by hand after
`cmake --build --preset firmware`:

    python3 scripts/firmware_size.py --build build/firmware [--check] [--markdown]

Figures:
  - the controller's own code: the symbols defined by the C library (libringleader_c.a: the C API
    and the C++ core's templates it instantiates, Eigen's inline code included) that are kept in
    the linked image, from `nm -S`: .text (code; the literal pools are in it), .rodata, .data, .bss;
  - the controller's static RAM: the library's .data + .bss plus the robot object the firmware
    declares statically (rl_robot, RL_ROBOT_BYTES);
  - stack of one control step: the library's frames (-fstack-usage, -fcallgraph-info=su) summed
    over the deepest call path from rl_robot_step (calls into the C library, e.g. expf, are not in
    that file and add their own frames), and the figure the emulated run measured (STACK line);
  - no malloc, free, operator new/delete, sbrk or iostream in the image (`nm`);
  - the whole image (`size`).
--check fails (exit 1) unless: own .text <= 16 KiB, own static RAM <= 4 KiB, no heap symbol.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import subprocess
import sys

TEXT_LIMIT = 16 * 1024
RAM_LIMIT = 4 * 1024
FORBIDDEN = re.compile(
    r"^(_?malloc|_?free|_?calloc|_?realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_sbrk|_sbrk_r|"
    r"memalign|aligned_alloc|posix_memalign|_Zn[wa][jm].*|_Zd[la]Pv.*|__cxa_allocate_exception|"
    r"_ZNSt8ios_base4Init.*)$"
)


def run(cmd: list[str]) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def nm_defined(nm: str, path: str) -> dict[str, tuple[str, int]]:
    """name -> (type letter, size) of the defined symbols with a size."""
    out: dict[str, tuple[str, int]] = {}
    for line in run([nm, "-S", "--defined-only", path]).splitlines():
        parts = line.split()
        if len(parts) == 4:
            _, size, kind, name = parts
            out[name] = (kind, int(size, 16))
    return out


def lib_symbols(nm: str, lib: str) -> set[str]:
    names = set()
    for line in run([nm, "--defined-only", lib]).splitlines():
        parts = line.split()
        if len(parts) == 3:
            names.add(parts[2])
    return names


def stack_from_callgraph(ci_files: list[str]) -> tuple[int, list[str], dict[str, int]]:
    """Deepest frame sum from rl_robot_step over the library's call graph (.ci, VCG)."""
    frames: dict[str, int] = {}
    labels: dict[str, str] = {}
    edges: dict[str, list[str]] = {}
    node_re = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
    edge_re = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
    for path in ci_files:
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                m = node_re.search(line)
                if m:
                    title, label = m.groups()
                    b = re.search(r"(\d+) bytes \((static|dynamic|dynamic,bounded)\)", label)
                    frames[title] = int(b.group(1)) if b else 0
                    labels[title] = label.split("\\n")[0]
                    continue
                m = edge_re.search(line)
                if m:
                    edges.setdefault(m.group(1), []).append(m.group(2))
    memo: dict[str, tuple[int, list[str]]] = {}

    def deepest(n: str, seen: frozenset[str]) -> tuple[int, list[str]]:
        if n in memo:
            return memo[n]
        best = (0, [])
        for c in edges.get(n, []):
            if c in seen:
                continue
            d = deepest(c, seen | {c})
            if d[0] > best[0]:
                best = d
        r = (frames.get(n, 0) + best[0], [n] + best[1])
        memo[n] = r
        return r

    root = "rl_robot_step"
    if root not in frames:
        return -1, [], frames
    total, path = deepest(root, frozenset({root}))
    named = [labels.get(p, p) + f" ({frames.get(p, 0)} B)" if p in frames else p + " (external)"
             for p in path]
    return total, named, frames


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", help="firmware build directory (default paths inside it)")
    ap.add_argument("--elf")
    ap.add_argument("--lib")
    ap.add_argument("--su-dir", help="where the library's .su/.ci files are (searched)")
    ap.add_argument("--qemu-output", help="the emulated run's output (for its STACK line)")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--size", default="arm-none-eabi-size")
    ap.add_argument("--state-symbol", default=r"robot(\.\d+)?",
                    help="regex of the firmware's static rl_robot object")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--markdown", action="store_true", help="print the docs' table")
    a = ap.parse_args()
    if a.build:
        a.elf = a.elf or os.path.join(a.build, "examples/firmware/ringleader_firmware.elf")
        a.lib = a.lib or os.path.join(a.build, "libringleader_c.a")
        a.su_dir = a.su_dir or a.build
        q = os.path.join(a.build, "examples/firmware/qemu_output.txt")
        a.qemu_output = a.qemu_output or (q if os.path.exists(q) else None)
    if not (a.elf and a.lib and a.su_dir):
        ap.error("give --build or --elf, --lib and --su-dir")

    ours = lib_symbols(a.nm, a.lib)
    image = nm_defined(a.nm, a.elf)
    sec = {"text": 0, "rodata": 0, "data": 0, "bss": 0}
    kept = []
    for name, (kind, size) in image.items():
        if name not in ours:
            continue
        k = kind.lower()
        key = {"t": "text", "w": "text", "r": "rodata", "d": "data", "b": "bss"}.get(k)
        if key is None:
            continue
        sec[key] += size
        kept.append((size, name))
    state = [(n, s) for n, (k, s) in image.items()
             if k.lower() in "bd" and re.fullmatch(a.state_symbol, n)]
    state_bytes = sum(s for _, s in state)
    own_ram = sec["data"] + sec["bss"] + state_bytes

    all_syms = [line.split()[-1] for line in run([a.nm, a.elf]).splitlines() if line.split()]
    forbidden = sorted({s for s in all_syms if FORBIDDEN.match(s)})

    sz = run([a.size, "-A", a.elf])
    whole = {}
    for line in sz.splitlines():
        p = line.split()
        if len(p) >= 2 and p[0].startswith(".") and p[1].isdigit():
            whole[p[0]] = int(p[1])
    flash = sum(v for k, v in whole.items() if k in (".isr_vector", ".text", ".ARM.exidx",
                                                      ".init_array", ".data"))
    ram = whole.get(".data", 0) + whole.get(".bss", 0)

    ci = [p for p in glob.glob(os.path.join(a.su_dir, "**", "*.ci"), recursive=True)
          if "ringleader_c" in os.path.basename(p)]
    stack_static, stack_path, _ = stack_from_callgraph(ci)
    measured = None
    if a.qemu_output and os.path.exists(a.qemu_output):
        with open(a.qemu_output, encoding="utf-8", errors="replace") as f:
            for line in f:
                m = re.match(r"STACK (\d+)", line)
                if m:
                    measured = int(m.group(1))

    kept.sort(reverse=True)
    print(f"image: {a.elf}")
    print(f"controller code (symbols of {os.path.basename(a.lib)} kept in the image): "
          f".text {sec['text']} B, .rodata {sec['rodata']} B, .data {sec['data']} B, "
          f".bss {sec['bss']} B")
    for size, name in kept[:8]:
        print(f"    {size:6d}  {name}")
    print(f"controller static RAM: {own_ram} B (library .data+.bss {sec['data'] + sec['bss']} B, "
          f"robot object {state_bytes} B: {', '.join(n for n, _ in state) or 'not found'})")
    print(f"stack of one control step: {stack_static} B in the library's frames along "
          + " -> ".join(stack_path))
    if measured is not None:
        print(f"stack of one control step measured under QEMU (libm included): {measured} B")
    print(f"heap symbols in the image: {', '.join(forbidden) if forbidden else 'none'}")
    print(f"whole image: flash {flash} B (.text {whole.get('.text', 0)}, .data {whole.get('.data', 0)}), "
          f"static RAM {ram} B (.data + .bss {whole.get('.bss', 0)})")

    if a.markdown:
        print()
        print("| figure | bytes | limit |")
        print("|---|---:|---:|")
        print(f"| controller `.text` (our symbols in the image) | {sec['text']} | {TEXT_LIMIT} |")
        print(f"| controller `.rodata` | {sec['rodata']} | |")
        print(f"| controller static RAM (library `.data`+`.bss` + `rl_robot`) | {own_ram} | {RAM_LIMIT} |")
        print(f"| stack, one control step: library frames (`-fstack-usage`, deepest path) | {stack_static} | |")
        if measured is not None:
            print(f"| stack, one control step: measured under QEMU (libm included) | {measured} | |")
        print(f"| whole image: flash (`.isr_vector`+`.text`+`.data` init) | {flash} | |")
        print(f"| whole image: static RAM (`.data`+`.bss`, stack not included) | {ram} | |")
        print(f"| `malloc`/`free`/`operator new` in the image | {'none' if not forbidden else ', '.join(forbidden)} | none |")

    bad = []
    if sec["text"] > TEXT_LIMIT:
        bad.append(f"controller .text {sec['text']} > {TEXT_LIMIT}")
    if own_ram > RAM_LIMIT:
        bad.append(f"controller static RAM {own_ram} > {RAM_LIMIT}")
    if not state:
        bad.append("the firmware's rl_robot object was not found")
    if forbidden:
        bad.append("heap symbols in the image: " + ", ".join(forbidden))
    if sec["text"] == 0:
        bad.append("no controller symbols found in the image")
    if a.check:
        for b in bad:
            print("FAIL: " + b)
        print("firmware_size: " + ("OK" if not bad else "FAILED"))
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
