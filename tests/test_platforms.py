"""Binaries for every platform, cross-compiled here by zig (build_fmu.py --platforms), the
universal darwin64 dylib among them (its slices; handsim.fmu.macho is tests/test_macho.py's),
for the FMI 2.0 FMU and the FMI 3.0 one.

Slow on a fresh machine: zig builds each target's C library the first time (minutes,
cached afterwards), so the release FMU is built once for the module."""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from handsim.core import build as c_compile
from handsim.fmu import cross_check
from handsim.fmu import driver as fmu_driver
from handsim.fmu import binaries as fmu_binaries
from handsim.fmu import macho
from handsim.fmu import package as fmu_package
from handsim.fmu import platforms
from handsim.model import read_model_file

from helpers import TEST_MODEL, shared_fmu

REPO = Path(__file__).resolve().parent.parent
LIPO = next((shutil.which(n) for n in ("llvm-lipo", *(f"llvm-lipo-{v}" for v in range(30, 9, -1)))
             if shutil.which(n)), None)
# what each folder of the release FMU must hold: (format, bits, instruction set)
WANT = {
    "linux64": ("elf", 64, "x86_64"),
    "win64": ("pe", 64, "x86_64"),
    "darwin64": ("macho", 64, "x86_64+aarch64"),    # universal: both slices (tests/test_macho.py)
    "aarch64-linux": ("elf", 64, "aarch64"),
    "aarch32-linux": ("elf", 32, "arm"),
}


@pytest.fixture(scope="module")
def release_fmu(tmp_path_factory) -> Path:
    """hand24 for every platform, built through the command line as a release is."""
    out = tmp_path_factory.mktemp("release") / "HandSim.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--platforms", "all", "--output", str(out)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.slow
def test_release_fmu_holds_one_binary_per_platform(release_fmu):
    with zipfile.ZipFile(release_fmu) as zf:
        binaries = {n for n in zf.namelist() if n.startswith("binaries/")}
    assert binaries == {f"binaries/{folder}/HandSim{suffix}"
                        for folder, suffix in (("linux64", ".so"), ("win64", ".dll"), ("darwin64", ".dylib"),
                                               ("aarch64-linux", ".so"), ("aarch32-linux", ".so"))}
    assert validate_fmu(str(release_fmu)) == []


@pytest.mark.slow
def test_every_binary_is_its_platforms_format_and_exports_exactly_the_fmi2_functions(release_fmu, tmp_path):
    reports = {r.name.split("/")[1]: r for r in fmu_binaries.check_fmu(release_fmu)}
    assert set(reports) == set(WANT)
    for folder, (fmt, bits, machine) in WANT.items():
        r = reports[folder]
        assert r.ok, r.line()
        assert (r.header.format, r.header.bits, r.header.machine) == (fmt, bits, machine), folder
        assert r.header.shared
    assert reports["aarch32-linux"].header.detail == "hard-float"
    # the export tables themselves, read again here
    with zipfile.ZipFile(release_fmu) as zf:
        for folder in WANT:
            name = next(n for n in zf.namelist() if n.startswith(f"binaries/{folder}/"))
            names = fmu_binaries.exported_symbols(zf.extract(name, tmp_path))
            allowed = fmu_binaries.MACHO_LINKER_SYMBOLS if folder == "darwin64" else set()
            assert names - allowed == fmu_binaries.FMI2_CS_FUNCTIONS, folder


@pytest.mark.slow
def test_linux_binaries_load_with_glibc_2_17(release_fmu):
    for r in fmu_binaries.check_fmu(release_fmu):
        if r.header.format == "elf":
            assert r.glibc is not None and r.glibc <= (2, 17), r.line()


@pytest.mark.slow
def test_macos_binary_loads_on_macos_11_and_names_no_build_folder(release_fmu, tmp_path):
    (r,) = [r for r in fmu_binaries.check_fmu(release_fmu) if r.header.format == "macho"]
    assert r.macos is not None and r.macos <= (11, 0, 0), r.line()
    with zipfile.ZipFile(release_fmu) as zf:
        for name in (n for n in zf.namelist() if n.startswith("binaries/")):
            data = zf.read(name)
            assert b"handsim-zig-" not in data and b"handsim-fmu-" not in data, name   # temporary build folders
    import lief
    dylib = lief.parse(zipfile.ZipFile(release_fmu).extract("binaries/darwin64/HandSim.dylib", tmp_path))
    assert dylib.libraries[0].name == "@rpath/HandSim.dylib"


@pytest.mark.slow
def test_darwin64_dylib_is_universal_and_each_slice_exports_only_fmi2(release_fmu, tmp_path):
    (r,) = [r for r in fmu_binaries.check_fmu(release_fmu) if r.name.startswith("binaries/darwin64/")]
    assert r.ok, r.line()
    assert r.name == "binaries/darwin64/HandSim.dylib"
    assert (r.header.format, r.header.machine, r.header.detail) == ("macho", "x86_64+aarch64", "universal")
    assert all(h.shared and h.bits == 64 for h in r.header.slices)
    assert r.macos is not None and r.macos <= (11, 0, 0)
    path = Path(zipfile.ZipFile(release_fmu).extract(r.name, tmp_path))
    by_slice = fmu_binaries.exported_symbols_by_slice(path)
    assert set(by_slice) == {"x86_64", "aarch64"}
    for machine, names in by_slice.items():
        assert names - fmu_binaries.MACHO_LINKER_SYMBOLS == fmu_binaries.FMI2_CS_FUNCTIONS, machine
    import lief
    lief.logging.disable()
    fat = lief.MachO.parse(str(path))
    assert fat.size == 2
    assert all(fat.at(k).libraries[0].name == "@rpath/HandSim.dylib" for k in range(2))
    del fat
    if LIPO:   # LLVM's lipo reads both slices and writes the same file from them
        data = path.read_bytes()
        subprocess.run([LIPO, str(path), "-verify_arch", "x86_64", "arm64"], check=True)
        parts = []
        for k, s in enumerate(macho.slices(data)):
            parts.append(tmp_path / f"slice{k}.dylib")
            parts[-1].write_bytes(macho.slice_bytes(data, s))
        subprocess.run([LIPO, "-create", *map(str, parts), "-output", str(tmp_path / "lipo.dylib")], check=True)
        assert (tmp_path / "lipo.dylib").read_bytes() == data


@pytest.mark.slow
def test_a_slice_with_wrong_exports_is_named(release_fmu, tmp_path):
    """One slice exporting a symbol besides the FMI functions, and lacking most of them, fails
    the check by name though the other slice is right."""
    good = Path(zipfile.ZipFile(release_fmu).extract("binaries/darwin64/HandSim.dylib", tmp_path))
    x86 = macho.slice_bytes(good.read_bytes(), macho.slices(good.read_bytes())[0])
    src = tmp_path / "bad.c"
    src.write_text('#define EXPORT __attribute__((visibility("default")))\n'
                   "EXPORT int fmi2DoStep(void);\nEXPORT int hs_leak(void);\n"
                   "int fmi2DoStep(void) { return 0; }\nint hs_leak(void) { return 1; }\n")
    arm = tmp_path / "arm" / "HandSim.dylib"
    p = platforms.Platform("bad", "darwin64", "aarch64-macos.11.0", ".dylib", "macho", "aarch64", "")
    platforms.compile_shared(p, [src], arm, [])
    bad = tmp_path / "bad" / "binaries" / "darwin64" / "HandSim.dylib"
    bad.parent.mkdir(parents=True)
    bad.write_bytes(macho.fat([x86, arm.read_bytes()]))
    r = fmu_binaries.check_binary("binaries/darwin64/HandSim.dylib", bad, "HandSim")
    assert not r.ok
    text = r.line()
    assert "the aarch64 slice does not export fmi2CancelStep" in text
    assert "the aarch64 slice exports 1 symbols besides the FMI 2.0 functions: hs_leak" in text
    assert "x86_64 slice" not in text
    # a thin x86-64 dylib is no longer what darwin64 holds
    thin_path = tmp_path / "thin" / "HandSim.dylib"
    thin_path.parent.mkdir()
    thin_path.write_bytes(x86)
    r = fmu_binaries.check_binary("binaries/darwin64/HandSim.dylib", thin_path, "HandSim")
    assert "expected macho x86_64+aarch64 in darwin64, found macho x86_64" in r.line()


@pytest.mark.slow
def test_glibc_2_17_build_gives_the_native_builds_results(release_fmu, hand_fmu):
    """The paper's test through fmpy: the zig-built linux64 binary (glibc 2.17 symbols,
    running on this machine's glibc) and the native gcc build agree bit for bit."""
    a = fmu_driver.simulate_fmu_paper_test(release_fmu)
    b = fmu_driver.simulate_fmu_paper_test(hand_fmu)
    from handsim.core import codegen
    from handsim.model.file import read_model_file
    h = codegen.solver_step(read_model_file("hand24")[0])
    assert a.dtype == b.dtype and len(a) == len(b) > 0.9 * 4.0 / h     # 4 s at the default solver.h
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name


@pytest.mark.slow
def test_arm_builds_run_the_paper_test_through_the_fmi_functions_under_qemu(hand_fmu, hand_model):
    """The FMU's sources (FMI glue, core, tables) with a small FMI driver, built by zig for
    aarch64 and 32-bit ARM (static, musl) and run by qemu-user: within 1e-9 rad of the
    native build over the whole test, and bit for bit the x86-64 musl build's angles (the
    processor and compiler change nothing; what differs from the native run is glibc's libm
    against musl's). The native driver itself gives what fmpy gives with the native FMU."""
    spec, _ = read_model_file("hand24")
    native = []
    results = cross_check.compare(spec, ("aarch64", "arm"), h=0.003, duration=4.0, native_out=native)
    assert [r.arch for r in results] == ["aarch64", "arm"]
    for r in results:
        assert r.steps == 1333
        assert r.max_abs_q_rad > 0.5          # the hand moved
        assert r.max_abs_dq_rad <= cross_check.TOLERANCE_RAD, r
        assert r.identical_to_x86_64_musl, r
    res = fmu_driver.simulate_fmu_paper_test(hand_fmu, h=0.003)
    q = fmu_driver.result_columns(res, "q", hand_model.dof_names)
    assert q.shape == native[0].shape
    assert np.array_equal(q, native[0])


@pytest.mark.slow
def test_device_fmu_puts_the_aarch64_binary_where_fmpy_looks_on_arm(tmp_path):
    """fmpy's FMI 2 loader on 64-bit ARM Linux reads binaries/linux64 (fmpy.platform is
    linux64 there): platform linux64-aarch64 puts the aarch64 build there."""
    out = fmu_package.build_fmu("hand24", tmp_path / "HandSim.fmu",
                              platforms=platforms.parse_platforms("linux64-aarch64")).path
    (r,) = fmu_binaries.check_fmu(out)
    assert r.name == "binaries/linux64/HandSim.so"
    assert r.ok and (r.header.format, r.header.machine) == ("elf", "aarch64"), r.line()


def test_platform_list_errors():
    with pytest.raises(ValueError, match="unknown platform 'win32'"):
        platforms.parse_platforms("linux64,win32")
    with pytest.raises(ValueError, match="both write binaries/linux64"):
        platforms.parse_platforms("linux64,linux64-aarch64")
    with pytest.raises(ValueError, match="no platform"):
        platforms.parse_platforms(" , ")
    assert [p.key for p in platforms.parse_platforms("all")] == list(platforms.ALL)
    assert [p.key for p in platforms.parse_platforms("win64,linux64,win64")] == ["win64", "linux64"]


def test_bad_platform_on_the_command_line_writes_nothing(tmp_path):
    out = tmp_path / "HandSim.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--platforms", "linux64,beos",
                           "--output", str(out)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2
    assert "unknown platform 'beos'" in proc.stderr
    assert not out.exists()


def test_missing_zig_is_a_clear_error_and_writes_nothing(tmp_path):
    out = tmp_path / "HandSim.fmu"
    real = platforms.importlib.util.find_spec
    with mock.patch.object(platforms.importlib.util, "find_spec",
                           lambda name, *a: None if name == platforms.ZIG_PACKAGE else real(name, *a)):
        with pytest.raises(c_compile.CompileError, match="pip install ziglang"):
            fmu_package.build_fmu("hand24", out, platforms=platforms.parse_platforms("win64"))
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_checker_refuses_a_binary_in_the_wrong_folder(hand_fmu, tmp_path):
    """The native linux64 binary moved into win64: wrong format and name, both said."""
    bad = tmp_path / "Bad.fmu"
    with zipfile.ZipFile(hand_fmu) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            name = item.filename.replace("binaries/linux64/", "binaries/win64/")
            dst.writestr(name, data)
    (r,) = fmu_binaries.check_fmu(bad)
    assert not r.ok
    assert "expected pe x86_64 in win64, found elf x86_64" in r.line()
    assert "HandSim.dll" in r.line()
    assert fmu_binaries.main([str(bad)]) == 1
    assert fmu_binaries.main([str(hand_fmu)]) == 0
    with pytest.raises(fmu_binaries.BinaryFormatError, match="not an ELF, PE or 64-bit Mach-O"):
        fmu_binaries.read_header(b"#!/bin/sh\n")


# ---------------------------------------------------------------------------------
# every platform (zig), in FMI 3.0's platform-tuple folders
# ---------------------------------------------------------------------------------

# In this module beside the FMI 2.0 release build, so that both run on one test worker, one after the
# other: the second finds every target's C library in zig's cache (side by side on two workers,
# each built them all, 150 s apiece).
@pytest.fixture(scope="module")
def release_fmu3(tmp_path_factory, release_fmu) -> Path:
    """hand24's FMI 3.0 FMU for every platform, built through the command line (after the
    FMI 2.0 one)."""
    out = tmp_path_factory.mktemp("release3") / "HandSim-fmi3.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--fmi", "3", "--platforms", "all",
                           "--model", str(TEST_MODEL), "--output", str(out)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.mark.slow
def test_release_fmu3_holds_every_platform_tuple_with_the_fmi3_exports(release_fmu3):
    want = {"x86_64-linux": ("elf", "x86_64"), "x86_64-windows": ("pe", "x86_64"),
            "x86_64-darwin": ("macho", "x86_64"), "aarch64-darwin": ("macho", "aarch64"),
            "aarch64-linux": ("elf", "aarch64"), "aarch32-linux": ("elf", "arm")}
    reports = fmu_binaries.check_fmu(release_fmu3)
    assert {r.name.split("/")[1]: (r.header.format, r.header.machine) for r in reports} == want
    for r in reports:
        assert r.ok and not r.missing and not r.extra, r.line()
        if r.header.format == "elf":
            assert r.glibc is not None and r.glibc <= (2, 17), r.line()
        if r.header.format == "macho":
            assert r.macos is not None and r.macos <= (11, 0, 0), r.line()
    assert validate_fmu(str(release_fmu3)) == []


@pytest.mark.slow
def test_zig_built_x86_64_linux_binary_gives_the_native_results(release_fmu3, tmp_path_factory):
    a = fmu_driver.simulate_fmu_paper_test(release_fmu3, t_end=1.5, fmi_type="CoSimulation")
    b = fmu_driver.simulate_fmu_paper_test(shared_fmu(tmp_path_factory, TEST_MODEL, fmi=3), t_end=1.5,
                                           fmi_type="CoSimulation")
    from handsim.core import codegen
    from handsim.model.file import read_model_file
    h = codegen.solver_step(read_model_file("hand24")[0])       # the default solver.h: one row a step
    assert a.dtype == b.dtype and len(a) == len(b) > 0.9 * 1.5 / h
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name
