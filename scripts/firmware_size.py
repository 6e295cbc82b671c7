#!/usr/bin/env python3
"""Size, RAM, stack and heap figures of the firmware example (docs/firmware.md).

Run by the firmware preset's ctest (`firmware_size`), or by hand after
`cmake --build --preset firmware`:

    python3 scripts/firmware_size.py --build build/firmware [--check] [--markdown]

Figures:
  - the library's own code: the symbols defined by the C library (libringleader_c.a: the C API
    and the C++ core's templates it instantiates, Eigen's inline code included) that are kept in
    the linked image, from `nm -S`: .text (code; the literal pools are in it), .rodata, .data,
    .bss; and split by the library's call graph (-fcallgraph-info) into what a firmware needs for
    one robot alone (reachable from rl_robot_* / rl_params_default) and for a robot in a swarm
    (reachable from rl_node_*);
  - the controller's static RAM: the library's .data + .bss plus the robot object the firmware
    declares statically (rl_robot, RL_ROBOT_BYTES);
  - the nodes' static RAM: the firmware's static rl_node array (RL_NODE_BYTES each) and one node's
    size (NODE_BYTES, NODE_OBJECT lines of the emulated run);
  - stack of one control step and of one node tick: the library's frames (-fstack-usage,
    -fcallgraph-info=su) summed over the deepest call path from rl_robot_step / rl_node_tick
    (calls into the C library, e.g. expf, are not in that file and add their own frames), and the
    figures the emulated run measured (STACK and STACK_TICK lines); the set-up calls' frames
    (rl_robot_init, rl_node_init);
  - no malloc, free, operator new/delete, sbrk or iostream in the image (`nm`);
  - the whole image (`size`).
--check fails (exit 1) unless: one robot's code <= 16 KiB, a node's code <= 24 KiB, controller
static RAM <= 4 KiB, one rl_node <= 16 KiB (when the emulated run's output is there), no heap
symbol.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import subprocess
import sys

TEXT_LIMIT = 16 * 1024       # one robot's code (rl_robot_*)
NODE_TEXT_LIMIT = 24 * 1024  # a robot in a swarm (rl_node_*)
RAM_LIMIT = 4 * 1024         # library .data + .bss + one rl_robot
NODE_LIMIT = 16 * 1024       # one rl_node (at the preset's capacities)
FORBIDDEN = re.compile(
    r"^(_?malloc|_?free|_?calloc|_?realloc|_malloc_r|_free_r|_calloc_r|_realloc_r|_sbrk|_sbrk_r|"
    r"memalign|aligned_alloc|posix_memalign|_Zn[wa][jm].*|_Zd[la]Pv.*|__cxa_allocate_exception|"
    r"_ZNSt8ios_base4Init.*)$"
)


def run(cmd: list[str]) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def nm_defined(nm: str, path: str) -> dict[str, tuple[str, int, int]]:
    """name -> (type letter, size, address) of the defined symbols with a size."""
    out: dict[str, tuple[str, int, int]] = {}
    for line in run([nm, "-S", "--defined-only", path]).splitlines():
        parts = line.split()
        if len(parts) == 4:
            addr, size, kind, name = parts
            out[name] = (kind, int(size, 16), int(addr, 16))
    return out


def lib_symbols(nm: str, lib: str) -> set[str]:
    names = set()
    for line in run([nm, "--defined-only", lib]).splitlines():
        parts = line.split()
        if len(parts) == 3:
            names.add(parts[2])
    return names


class CallGraph:
    """The library's call graph from GCC's .ci files (VCG): frames, labels, edges. Names are the
    linker's (a file-local function's "path:" prefix dropped), as `nm` prints them."""

    def __init__(self, ci_files: list[str]) -> None:
        self.frames: dict[str, int] = {}
        self.labels: dict[str, str] = {}
        self.edges: dict[str, list[str]] = {}
        node_re = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
        edge_re = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
        for path in ci_files:
            with open(path, encoding="utf-8", errors="replace") as f:
                for line in f:
                    m = node_re.search(line)
                    if m:
                        title, label = self.name(m.group(1)), m.group(2)
                        b = re.search(r"(\d+) bytes \((static|dynamic|dynamic,bounded)\)", label)
                        self.frames[title] = int(b.group(1)) if b else 0
                        self.labels[title] = label.split("\\n")[0]
                        continue
                    m = edge_re.search(line)
                    if m:
                        self.edges.setdefault(self.name(m.group(1)), []).append(self.name(m.group(2)))

    @staticmethod
    def name(title: str) -> str:
        n = title.rsplit(":", 1)[1] if ":" in title else title
        # A complete-object constructor/destructor (C1/D1) is an alias of the base-object one
        # (C2/D2), the symbol nm lists.
        return re.sub(r"([CD])1E", r"\g<1>2E", n)

    def deepest(self, root: str) -> tuple[int, list[str]]:
        """Largest frame sum over the call paths from root, and that path (-1 if root unknown)."""
        if root not in self.frames:
            return -1, []
        memo: dict[str, tuple[int, list[str]]] = {}

        def go(n: str, seen: frozenset[str]) -> tuple[int, list[str]]:
            if n in memo:
                return memo[n]
            best: tuple[int, list[str]] = (0, [])
            for c in self.edges.get(n, []):
                if c in seen:
                    continue
                d = go(c, seen | {c})
                if d[0] > best[0]:
                    best = d
            r = (self.frames.get(n, 0) + best[0], [n] + best[1])
            memo[n] = r
            return r

        return go(root, frozenset({root}))

    def named(self, path: list[str]) -> str:
        return " -> ".join(self.labels.get(p, p) + f" ({self.frames.get(p, 0)} B)"
                           if p in self.frames else p + " (external)" for p in path)

    def reachable(self, roots: list[str]) -> set[str]:
        out: set[str] = set()
        todo = [r for r in roots]
        while todo:
            n = todo.pop()
            if n in out:
                continue
            out.add(n)
            todo.extend(self.edges.get(n, []))
        return out


def first_int(path: str | None, tag: str) -> int | None:
    """The number on the emulated run's line `TAG n`, if any."""
    if not path or not os.path.exists(path):
        return None
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            m = re.match(re.escape(tag) + r" (\d+)$", line.strip())
            if m:
                return int(m.group(1))
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", help="firmware build directory (default paths inside it)")
    ap.add_argument("--elf")
    ap.add_argument("--lib")
    ap.add_argument("--su-dir", help="where the library's .su/.ci files are (searched)")
    ap.add_argument("--qemu-output", help="the emulated run's output (its STACK*, NODE_* lines)")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--size", default="arm-none-eabi-size")
    ap.add_argument("--state-symbol", default=r"robot(\.\d+)?",
                    help="regex of the firmware's static rl_robot object")
    ap.add_argument("--nodes-symbol", default=r"nodes(\.\d+)?",
                    help="regex of the firmware's static rl_node array")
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
    code: dict[str, int] = {}
    seen_at: set[int] = set()
    for name, (kind, size, addr) in sorted(image.items()):
        if name not in ours:
            continue
        k = kind.lower()
        key = {"t": "text", "w": "text", "r": "rodata", "d": "data", "b": "bss"}.get(k)
        if key is None or addr in seen_at:  # an alias (C1/C2 constructors): counted once
            continue
        seen_at.add(addr)
        sec[key] += size
        kept.append((size, name))
        if key == "text":
            code[CallGraph.name(name)] = size

    def static_objects(pattern: str) -> list[tuple[str, int]]:
        return [(n, sz) for n, (k, sz, _) in image.items()
                if k.lower() in "bd" and re.fullmatch(pattern, n)]

    state = static_objects(a.state_symbol)
    state_bytes = sum(sz for _, sz in state)
    own_ram = sec["data"] + sec["bss"] + state_bytes
    nodes = static_objects(a.nodes_symbol)
    nodes_bytes = sum(sz for _, sz in nodes)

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
    cg = CallGraph(ci)
    stack_static, stack_path = cg.deepest("rl_robot_step")
    tick_static, tick_path = cg.deepest("rl_node_tick")
    recv_static, _ = cg.deepest("rl_node_receive")
    setup = {r: cg.deepest(r)[0] for r in ("rl_robot_init", "rl_node_init", "rl_node_start",
                                           "rl_node_reset")}
    measured = first_int(a.qemu_output, "STACK")
    measured_tick = first_int(a.qemu_output, "STACK_TICK")
    node_bytes = first_int(a.qemu_output, "NODE_BYTES")
    node_object = first_int(a.qemu_output, "NODE_OBJECT")

    # The library's code a firmware needs: reachable from the API functions it calls.
    api = [n for n in code if n.startswith("rl_")]
    robot_roots = [n for n in api if n.startswith("rl_robot_") or n == "rl_params_default"]
    node_roots = [n for n in api if n.startswith("rl_node_")]
    robot_code = sum(code[n] for n in cg.reachable(robot_roots) if n in code)
    node_code = sum(code[n] for n in cg.reachable(node_roots) if n in code)

    kept.sort(reverse=True)
    print(f"image: {a.elf}")
    print(f"library code (symbols of {os.path.basename(a.lib)} kept in the image): "
          f".text {sec['text']} B, .rodata {sec['rodata']} B, .data {sec['data']} B, "
          f".bss {sec['bss']} B")
    for size, name in kept[:8]:
        print(f"    {size:6d}  {name}")
    print(f"  of which reachable from rl_robot_* (one robot): {robot_code} B; "
          f"from rl_node_* (a robot in a swarm): {node_code} B")
    print(f"controller static RAM: {own_ram} B (library .data+.bss {sec['data'] + sec['bss']} B, "
          f"robot object {state_bytes} B: {', '.join(n for n, _ in state) or 'not found'})")
    print(f"nodes' static RAM: {nodes_bytes} B ({', '.join(n for n, _ in nodes) or 'not found'}); "
          f"one rl_node {node_bytes} B (object {node_object} B)")
    print("stack of one control step: "
          f"{stack_static} B in the library's frames along {cg.named(stack_path)}")
    if measured is not None:
        print(f"stack of one control step measured under QEMU (libm included): {measured} B")
    print(f"stack of one node tick: {tick_static} B in the library's frames along "
          f"{cg.named(tick_path)}")
    if measured_tick is not None:
        print(f"stack of one node tick measured under QEMU (libm included): {measured_tick} B")
    print(f"stack of rl_node_receive: {recv_static} B; set-up: rl_robot_init "
          f"{setup['rl_robot_init']} B, rl_node_init {setup['rl_node_init']} B, rl_node_start "
          f"{setup['rl_node_start']} B, rl_node_reset {setup['rl_node_reset']} B (library frames)")
    print(f"heap symbols in the image: {', '.join(forbidden) if forbidden else 'none'}")
    print(f"whole image: flash {flash} B (.text {whole.get('.text', 0)}, .data {whole.get('.data', 0)}), "
          f"static RAM {ram} B (.data + .bss {whole.get('.bss', 0)})")

    if a.markdown:
        def opt(v: int | None) -> str:
            return "-" if v is None else str(v)

        print()
        print("| figure | bytes | limit |")
        print("|---|---:|---:|")
        print(f"| library `.text` in the image (our symbols, `nm -S`; both APIs) | {sec['text']} | |")
        print(f"| of it, one robot (reachable from `rl_robot_*`) | {robot_code} | {TEXT_LIMIT} |")
        print(f"| of it, a robot in a swarm (reachable from `rl_node_*`) | {node_code} | {NODE_TEXT_LIMIT} |")
        print(f"| library `.rodata` | {sec['rodata']} | |")
        print(f"| controller static RAM (library `.data`+`.bss` + `rl_robot`) | {own_ram} | {RAM_LIMIT} |")
        print(f"| one `rl_node` (`sizeof`, `RL_NODE_BYTES`; the C++ object) | {opt(node_bytes)} ({opt(node_object)}) | {NODE_LIMIT} |")
        print(f"| the example's nodes (`static rl_node nodes[5]`) | {nodes_bytes} | |")
        print(f"| stack, one control step: library frames (`-fstack-usage`, deepest path) | {stack_static} | |")
        print(f"| stack, one control step: measured under QEMU (libm included) | {opt(measured)} | |")
        print(f"| stack, one node tick: library frames (deepest path) | {tick_static} | |")
        print(f"| stack, one node tick: measured under QEMU (libm included) | {opt(measured_tick)} | |")
        print(f"| stack, one `rl_node_receive` (library frames) | {recv_static} | |")
        print(f"| stack, set-up: `rl_robot_init` / `rl_node_init` / `rl_node_start`, `rl_node_reset` "
              f"(library frames) | {setup['rl_robot_init']} / {setup['rl_node_init']} / "
              f"{setup['rl_node_start']}, {setup['rl_node_reset']} | |")
        print(f"| whole image: flash (`.isr_vector`+`.text`+`.data` init) | {flash} | |")
        print(f"| whole image: static RAM (`.data`+`.bss`, stack not included) | {ram} | |")
        print(f"| `malloc`/`free`/`operator new` in the image | {'none' if not forbidden else ', '.join(forbidden)} | none |")

    bad = []
    if robot_code > TEXT_LIMIT:
        bad.append(f"one robot's code {robot_code} > {TEXT_LIMIT}")
    if node_code > NODE_TEXT_LIMIT:
        bad.append(f"a node's code {node_code} > {NODE_TEXT_LIMIT}")
    if own_ram > RAM_LIMIT:
        bad.append(f"controller static RAM {own_ram} > {RAM_LIMIT}")
    if not state:
        bad.append("the firmware's rl_robot object was not found")
    if not nodes:
        bad.append("the firmware's rl_node array was not found")
    if node_bytes is not None and node_bytes > NODE_LIMIT:
        bad.append(f"one rl_node: {node_bytes} > {NODE_LIMIT}")
    if node_bytes is None and a.qemu_output and os.path.exists(a.qemu_output):
        bad.append("the emulated run printed no NODE_BYTES line")
    if forbidden:
        bad.append("heap symbols in the image: " + ", ".join(forbidden))
    if sec["text"] == 0 or robot_code == 0 or node_code == 0:
        bad.append("no library symbols found in the image (or none reachable from the API)")
    if stack_static < 0 or tick_static < 0:
        bad.append("rl_robot_step / rl_node_tick not in the library's call graph (.ci)")
    if a.check:
        for b in bad:
            print("FAIL: " + b)
        print("firmware_size: " + ("OK" if not bad else "FAILED"))
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
