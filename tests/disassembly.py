"""objdump -d read as functions and loops, for the tests that check object code (x86-64)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

Instruction = tuple[int, str]  # (address, text)


def disassemble(path: Path) -> str:
    """objdump -d's text of an object or binary (objdump comes with binutils, as the compiler does)."""
    return subprocess.run(["objdump", "-d", "--no-show-raw-insn", "-C", str(path)], capture_output=True, text=True,
                          check=True).stdout


def functions_of(disassembly: str) -> dict[str, list[Instruction]]:
    """objdump -d's functions: name -> [(address, instruction text)]."""
    functions: dict[str, list[Instruction]] = {}
    current: list[Instruction] | None = None
    for line in disassembly.splitlines():
        header = re.match(r"^[0-9a-f]+ <(.*)>:$", line)
        if header:
            current = functions.setdefault(header.group(1), [])
            continue
        instruction = re.match(r"^\s+([0-9a-f]+):\s+(.*)$", line)
        if instruction and current is not None:
            current.append((int(instruction.group(1), 16), instruction.group(2).strip()))
    return functions


def loops_of(body: list[Instruction]) -> list[list[str]]:
    """The instructions of each backward jump's range: a loop's body, inner loops included."""
    loops = []
    for address, text in body:
        jump = re.match(r"^j\w+\s+([0-9a-f]+) <", text)
        if jump and int(jump.group(1), 16) <= address:
            start = int(jump.group(1), 16)
            loops.append([t for a, t in body if start <= a <= address])
    return loops
