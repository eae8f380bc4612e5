"""The float C export on an emulated 216 MHz Cortex-M7: cross-compiled, run, its instructions counted.

:func:`build_m7` compiles an export (:func:`~.export.export_c`, ``real="float"``) with Debian's
``arm-none-eabi-gcc`` for ``-mcpu=cortex-m7 -mfpu=fpv5-sp-d16 -mfloat-abi=hard -mthumb`` and the
export's warning flags, links it bare-metal (no start-up code, no C library: c/m7.ld) with a small
harness (c/m7_harness.c), and :class:`M7` runs its functions in ``unicorn`` (QEMU's ARM core as a
Python library), counting every instruction executed.

Cycle model (stated, not measured on silicon): one cycle per instruction, except VDIV.F32 and
VSQRT.F32 at 14 cycles each (the Cortex-M7's latencies); the M7's dual issue is not credited and
flash wait states and branch penalties are not charged (code and tables in TCM or cache-resident).
The instruction count is exact for the compiled code: each basic block unicorn runs is walked
through the disassembly (``arm-none-eabi-objdump``), so the count is that of a per-instruction
hook at a fraction of its cost.

RAM: the plan struct (static) plus the deepest stack a call reached (the stack is filled with a
pattern before each call and scanned after it). Flash: ``.text`` + ``.rodata`` of the linked image.
"""
from __future__ import annotations

import re
import shutil
import struct
import subprocess
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..errors import MissingDependencyError, PlannerError
from .export import C_FLAGS, CExport

__all__ = ["M7_FLAGS", "CYCLES_PER_INSTRUCTION", "DIVIDE_CYCLES", "M7Image", "M7", "build_m7", "CallCount",
           "TOOLCHAIN_PACKAGES", "undefined_symbols"]

#: the Cortex-M7 target: single-precision FPU (fpv5-sp-d16: float only), hard-float calls, Thumb-2
M7_FLAGS = ("-mcpu=cortex-m7", "-mfpu=fpv5-sp-d16", "-mfloat-abi=hard", "-mthumb")
#: the cycle model: one cycle per instruction, VDIV.F32 / VSQRT.F32 14 cycles (their M7 latency)
CYCLES_PER_INSTRUCTION = 1
DIVIDE_CYCLES = 14
#: the Debian packages of the cross-compiler (the Makefile's ``arm-toolchain`` installs them)
TOOLCHAIN_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi")

_FLASH, _FLASH_SIZE = 0x08000000, 0x200000
_RAM, _RAM_SIZE = 0x20000000, 0x40000
_STACK_TOP = _RAM + _RAM_SIZE
_STACK_PATTERN = 0xA5
_RETURN = 0x08100000  # a return address in mapped code: the emulation stops when it gets there
_SLOW = re.compile(r"^\s*(vdiv|vsqrt)", re.IGNORECASE)


@dataclass(frozen=True)
class M7Image:
    """A linked firmware image: elf path, symbol addresses, flash (text + rodata) and static RAM [bytes]."""

    elf: Path
    symbols: dict
    flash_bytes: int
    static_ram_bytes: int
    plan_bytes: int


@dataclass(frozen=True)
class CallCount:
    """One emulated call: instructions executed, VDIV/VSQRT among them, cycles by the model above,
    the deepest stack it used [bytes] and the return value (r0)."""

    instructions: int
    slow: int
    cycles: int
    stack_bytes: int
    result: int


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise MissingDependencyError(
            f"{name} not found: install Debian's {' '.join(TOOLCHAIN_PACKAGES)} (make arm-toolchain)")
    return path


def _run(cmd: list[str]) -> str:
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        raise PlannerError(f"{' '.join(cmd)} failed ({run.returncode}): {run.stderr.strip()[:2000]}")
    return run.stdout


def build_m7(export: CExport, out_dir: str | Path) -> M7Image:
    """Cross-compile a float export with the harness for the Cortex-M7 and link it bare-metal.

    Raises
    ------
    MissingDependencyError — no ``arm-none-eabi-gcc``; PlannerError — the compiler refused (its
        messages: every warning of :data:`~.export.C_FLAGS` is an error); InvalidParameterError
        — a double export (the M7's FPU is single precision)
    """
    from ..errors import InvalidParameterError

    if export.real != "float":
        raise InvalidParameterError(f"the Cortex-M7 build takes a float export, not {export.real!r}")
    cc = _tool("arm-none-eabi-gcc")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    here = resources.files("tsa_topp.online") / "c"
    harness, script = out / "m7_harness.c", out / "m7.ld"
    harness.write_text((here / "m7_harness.c").read_text(encoding="utf-8").replace("tsa_online", export.header.stem))
    script.write_text((here / "m7.ld").read_text(encoding="utf-8"))
    # the check recomputes each sample's path terms at every candidate duration: keeping them (the
    # host's default) takes export.workspace_bytes of stack, 17 kB in float at N = 100
    flags = [*C_FLAGS, *M7_FLAGS, f"-D{export.header.stem.upper()}_KEEP_PATH=0", "-ffunction-sections",
             "-fdata-sections", "-I", str(export.header.parent)]
    objs = []
    for src in (export.source, harness):
        obj = out / (src.stem + ".o")
        _run([cc, *flags, "-c", str(src), "-o", str(obj)])
        objs.append(obj)
    elf = out / "m7.elf"
    _run([cc, *M7_FLAGS, "-nostartfiles", "-nostdlib", "-T", str(script), "-Wl,--gc-sections",
          "-Wl,-e,m7_plan", "-Wl,--undefined=m7_sample", *map(str, objs), "-lc", "-lgcc", "-o", str(elf)])
    symbols = {}
    for line in _run([_tool("arm-none-eabi-nm"), "-S", str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 4:
            symbols[parts[3]] = (int(parts[0], 16), int(parts[1], 16))
        elif len(parts) == 3:
            symbols[parts[2]] = (int(parts[0], 16), 0)
    sizes = {}
    for line in _run([_tool("arm-none-eabi-size"), "-A", str(elf)]).splitlines()[2:]:
        parts = line.split()
        if len(parts) == 3 and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return M7Image(elf, symbols, flash_bytes=sizes.get(".text", 0) + sizes.get(".rodata", 0) + sizes.get(".data", 0),
                   static_ram_bytes=sizes.get(".data", 0) + sizes.get(".bss", 0),
                   plan_bytes=symbols["m7_plan_buf"][1])


def undefined_symbols(obj: str | Path) -> list[str]:
    """``arm-none-eabi-nm -u`` of an object or image: the symbols it takes from elsewhere."""
    return [line.split()[-1] for line in _run([_tool("arm-none-eabi-nm"), "-u", str(obj)]).splitlines() if line.strip()]


def _sections(elf: Path):
    """(address, bytes) of every allocated section with contents (ELF32 little-endian)."""
    data = elf.read_bytes()
    shoff, = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x2E)
    for i in range(shnum):
        _, typ, flags, addr, off, size = struct.unpack_from("<IIIIII", data, shoff + i * shentsize)
        if flags & 0x2 and size:  # SHF_ALLOC
            yield addr, (data[off:off + size] if typ != 8 else bytes(size))  # 8: NOBITS (.bss)


class M7:
    """An emulated Cortex-M7 running one :class:`M7Image`; call the harness's functions by name.

    Raises
    ------
    MissingDependencyError — ``unicorn`` is not installed (the ``firmware`` extra)
    """

    def __init__(self, image: M7Image):
        try:
            import unicorn
            from unicorn import arm_const
        except ImportError:
            raise MissingDependencyError("unicorn not installed: pip install 'tsa-topp[firmware]'") from None
        self._uc_mod, self._arm = unicorn, arm_const
        self.image = image
        uc = unicorn.Uc(unicorn.UC_ARCH_ARM, unicorn.UC_MODE_THUMB | unicorn.UC_MODE_MCLASS)
        uc.ctl_set_cpu_model(arm_const.UC_CPU_ARM_CORTEX_M7)
        uc.mem_map(_FLASH, _FLASH_SIZE)
        uc.mem_map(_RAM, _RAM_SIZE)
        for addr, blob in _sections(image.elf):
            uc.mem_write(addr, blob)
        uc.mem_write(_RETURN, b"\x00\xbf" * 4)  # nop: where a call returns to
        self.uc = uc
        self._static_end = max(a + len(b) for a, b in _sections(image.elf) if a >= _RAM)
        self._sizes, self._slow = self._disassembly()
        self._blocks: dict[tuple[int, int], tuple[int, int]] = {}
        self._count = [0, 0]
        uc.hook_add(unicorn.UC_HOOK_BLOCK, self._on_block)

    def _disassembly(self) -> tuple[dict[int, int], set[int]]:
        sizes, slow = {}, set()
        for line in _run([_tool("arm-none-eabi-objdump"), "-d", str(self.image.elf)]).splitlines():
            m = re.match(r"^\s*([0-9a-f]+):\t((?:[0-9a-f]{4} ?)+)\s*\t(.*)$", line)
            if m:
                addr = int(m.group(1), 16)
                sizes[addr] = 2 * len(m.group(2).split())
                if _SLOW.match(m.group(3)):
                    slow.add(addr)
        return sizes, slow

    def _on_block(self, uc, address: int, size: int, _user) -> None:
        key = (address, size)
        got = self._blocks.get(key)
        if got is None:
            n = s = 0
            a = address
            while a < address + size:
                step = self._sizes.get(a)
                if step is None:  # not in the disassembly (the return stub): count as one instruction
                    step = 2
                n += 1
                s += a in self._slow
                a += step
            got = self._blocks[key] = (n, s)
        self._count[0] += got[0]
        self._count[1] += got[1]

    def write_float(self, symbol: str, offset: int, value: float) -> None:
        self.uc.mem_write(self.image.symbols[symbol][0] + offset, struct.pack("<f", value))

    def read(self, symbol: str, size: int | None = None) -> bytes:
        addr, sym_size = self.image.symbols[symbol]
        return bytes(self.uc.mem_read(addr, size or sym_size))

    def call(self, function: str, *floats: float) -> CallCount:
        """Call ``function`` with float arguments (s0, s1, …: the hard-float ABI); count it."""
        uc, A = self.uc, self._arm
        span = _STACK_TOP - self._static_end - 64
        uc.mem_write(_STACK_TOP - span, bytes([_STACK_PATTERN]) * span)
        for i, x in enumerate(floats):
            uc.reg_write(getattr(A, f"UC_ARM_REG_S{i}"), struct.unpack("<I", struct.pack("<f", x))[0])
        uc.reg_write(A.UC_ARM_REG_SP, _STACK_TOP)
        uc.reg_write(A.UC_ARM_REG_LR, _RETURN | 1)
        self._count = [0, 0]
        entry = self.image.symbols[function][0]
        uc.emu_start(entry | 1, _RETURN, count=50_000_000)
        n, s = self._count  # the return stub is never run: emu_start stops at its address
        stack = bytes(uc.mem_read(_STACK_TOP - span, span))
        used = span - next((i for i, b in enumerate(stack) if b != _STACK_PATTERN), span)
        cycles = CYCLES_PER_INSTRUCTION * n + (DIVIDE_CYCLES - CYCLES_PER_INSTRUCTION) * s
        result = uc.reg_read(A.UC_ARM_REG_R0)
        return CallCount(n, s, cycles, used, result if result < 2**31 else result - 2**32)
