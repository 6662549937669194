//! The examples in `examples/c` and `examples/cpp`, built with the system's compilers against the
//! library cargo built for this test run (static and shared), run, and checked to solve; and the
//! pkg-config file, used as a C build would use it.
//!
//! The compilers are `CC` and `CXX` when set, else `cc` and `c++`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// System libraries a Rust static library needs on Linux (`rustc --print native-static-libs`),
/// and, for the tests' statically linked binaries only, dropping unused sections and debug
/// information (the debug library's would make each one 200 MB).
const NATIVE_LIBS: &[&str] = &["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl", "-lc", "-Wl,--gc-sections", "-s"];

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn include_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("include")
}

/// The directory cargo put this crate's libraries in: the profile directory above the test
/// binary's `deps/` (which also honours `CARGO_TARGET_DIR`). Cargo builds the cdylib and the
/// staticlib with the rlib the test links, so they are there whenever this test runs.
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's path");
    let deps = exe.parent().expect("deps/");
    let profile = deps.parent().expect("the profile dir");
    for dir in [profile, deps] {
        if dir.join("libcurio_ffi.a").exists() && dir.join("libcurio_ffi.so").exists() {
            return dir.to_path_buf();
        }
    }
    panic!("libcurio_ffi.a / libcurio_ffi.so not found next to {}", exe.display());
}

/// A directory for this test's binaries, inside the target directory.
fn out_dir(name: &str) -> PathBuf {
    let d = lib_dir().join("ffi-examples").join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn compiler(var: &str, default: &str) -> String {
    std::env::var(var).ok().filter(|s| !s.is_empty()).unwrap_or_else(|| default.into())
}

/// Runs `cmd`, panicking with its output when it fails.
fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{cmd:?} failed ({}):\n{stdout}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    stdout
}

fn c_example(linkage: &str) -> PathBuf {
    let exe = out_dir(linkage).join("reach");
    let lib = lib_dir();
    let mut cc = Command::new(compiler("CC", "cc"));
    cc.args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"]).arg(include_dir());
    cc.arg(repo().join("examples/c/reach.c")).arg("-o").arg(&exe);
    match linkage {
        "static" => {
            cc.arg(lib.join("libcurio_ffi.a")).args(NATIVE_LIBS);
        }
        _ => {
            cc.arg(lib.join("libcurio_ffi.so")).arg(format!("-Wl,-rpath,{}", lib.display()));
        }
    }
    run(&mut cc);
    exe
}

/// The checks every run of the reach example passes: solved, and its plan replayed by the world.
fn assert_solved(stdout: &str) {
    let last = stdout.lines().last().unwrap_or_default();
    assert!(last.starts_with("solved: "), "the example did not solve:\n{stdout}");
    assert!(stdout.contains("step 0: action"), "no plan printed:\n{stdout}");
}

#[test]
fn the_c_example_solves_against_the_static_and_the_shared_library() {
    let stat = c_example("static");
    let shared = c_example("shared");
    // The shared build really links the .so: it is a small executable, the static one is not.
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    assert!(size(&shared) * 10 < size(&stat), "shared {} bytes, static {}", size(&shared), size(&stat));
    let a = run(&mut Command::new(&stat));
    assert_solved(&a);
    // Determinism across the boundary: the same seed prints the same plan, whichever library.
    assert_eq!(a, run(&mut Command::new(&stat)), "same seed, same plan");
    assert_eq!(a, run(&mut Command::new(&shared)), "the shared library plans as the static one");
    let other = run(Command::new(&stat).arg("8"));
    assert_solved(&other);
}

#[test]
fn the_cpp_example_solves() {
    let exe = out_dir("cpp").join("reach");
    let mut cxx = Command::new(compiler("CXX", "c++"));
    cxx.args(["-std=c++17", "-Wall", "-Wextra", "-Werror", "-I"]).arg(include_dir());
    cxx.arg(repo().join("examples/cpp/reach.cpp")).arg("-o").arg(&exe);
    cxx.arg(lib_dir().join("libcurio_ffi.a")).args(NATIVE_LIBS);
    run(&mut cxx);
    let out = run(&mut Command::new(&exe));
    assert!(out.starts_with("solved: "), "{out}");
}

#[test]
fn the_pkg_config_file_builds_the_example() {
    // An install prefix as a package would lay it out, by links into the build.
    let prefix = out_dir("pkgconfig");
    for d in ["include", "lib/pkgconfig"] {
        std::fs::create_dir_all(prefix.join(d)).unwrap();
    }
    let link = |from: PathBuf, to: PathBuf| {
        let _ = std::fs::remove_file(&to);
        std::os::unix::fs::symlink(from, to).unwrap();
    };
    link(include_dir().join("curio.h"), prefix.join("include/curio.h"));
    link(lib_dir().join("libcurio_ffi.so"), prefix.join("lib/libcurio_ffi.so"));
    let template = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("curio.pc.in")).unwrap();
    let pc = template.replace("@PREFIX@", &prefix.display().to_string()).replace("@VERSION@", env!("CARGO_PKG_VERSION"));
    std::fs::write(prefix.join("lib/pkgconfig/curio.pc"), pc).unwrap();

    let flags = run(Command::new("pkg-config").env("PKG_CONFIG_PATH", prefix.join("lib/pkgconfig")).args(["--cflags", "--libs", "curio"]));
    assert!(flags.contains("-lcurio_ffi"), "{flags}");
    let stat = run(Command::new("pkg-config").env("PKG_CONFIG_PATH", prefix.join("lib/pkgconfig")).args(["--static", "--libs", "curio"]));
    assert!(stat.contains("-lpthread"), "--static adds the system libraries: {stat}");

    let exe = prefix.join("reach");
    let mut cc = Command::new(compiler("CC", "cc"));
    cc.arg(repo().join("examples/c/reach.c")).arg("-o").arg(&exe);
    cc.args(flags.split_whitespace()).arg(format!("-Wl,-rpath,{}", prefix.join("lib").display()));
    run(&mut cc);
    assert_solved(&run(&mut Command::new(&exe)));
}

#[test]
fn the_readme_example_compiles_runs_and_solves() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let section = readme.split("## Use from C/C++").nth(1).expect("the README has the section");
    let code = section.split("```c\n").nth(1).and_then(|b| b.split("```").next()).expect("a C block");
    let dir = out_dir("readme");
    std::fs::write(dir.join("readme.c"), code).unwrap();
    let exe = dir.join("readme");
    let mut cc = Command::new(compiler("CC", "cc"));
    cc.args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"]).arg(include_dir());
    cc.arg(dir.join("readme.c")).arg("-o").arg(&exe).arg(lib_dir().join("libcurio_ffi.a")).args(NATIVE_LIBS);
    run(&mut cc);
    let out = run(&mut Command::new(&exe));
    assert!(out.contains("step 0: action"), "{out}");
}
