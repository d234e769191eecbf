//! Packages the FMU: `cargo run --release -p fmu-build [-- --write-model-description]`.
//!
//! 1. builds the cdylib (`cargo build --release --lib -p piston-lubrication`, a child process);
//! 2. asks the built library for its model description (`piston_model_description_xml`) and
//!    checks that the committed top-level `modelDescription.xml` equals it (or rewrites the
//!    file with `--write-model-description`);
//! 3. writes `target/fmu/PistonLubrication.fmu`: modelDescription.xml, the binary under
//!    binaries/<platform>/, documentation/index.html (generated from the XML), model.png and
//!    the repository's `resources/` files (the reference engine's tables).
//!
//! With `--cross-check` it then builds the `piston` command and runs `piston cross-check`,
//! which writes the FMI Cross-Check tree `target/cross-check/fmus/2.0/cs/<platform>/
//! PistonLubrication/<version>/PistonLubrication/` (the FMU, `_ref.opt`, `_in.csv`,
//! `_ref.csv` computed by the library, `ReadMe.txt`; see docs/fmi.md).
//!
//! It knows nothing of the main crate's internals: only the built binary and the XML.

mod doc;
mod icon;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const MODEL_IDENTIFIER: &str = "PistonLubrication";

fn main() -> ExitCode {
    match run() {
        Ok(path) => {
            println!("fmu-build: wrote {}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("fmu-build: {e}");
            ExitCode::FAILURE
        }
    }
}

fn platform() -> Result<(&'static str, &'static str, &'static str), String> {
    // (FMI platform folder, library prefix, library suffix)
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") | ("linux", "aarch64") => Ok(("linux64", "lib", ".so")),
        ("macos", _) => Ok(("darwin64", "lib", ".dylib")),
        ("windows", "x86_64") => Ok(("win64", "", ".dll")),
        (os, arch) => Err(format!("no FMI 2.0 platform folder for {os}/{arch}")),
    }
}

fn run() -> Result<PathBuf, String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let write_xml = args.iter().any(|a| a == "--write-model-description");
    let no_build = args.iter().any(|a| a == "--no-build");
    let cross_check = args.iter().any(|a| a == "--cross-check");
    if let Some(bad) = args.iter().find(|a| {
        !matches!(
            a.as_str(),
            "--write-model-description" | "--no-build" | "--cross-check"
        )
    }) {
        return Err(format!(
            "unknown argument '{bad}' (accepted: --write-model-description, --no-build, --cross-check)"
        ));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .ok_or("no workspace root")?
        .to_path_buf();
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map(|p| if p.is_relative() { root.join(p) } else { p })
        .unwrap_or_else(|| root.join("target"));
    let (folder, prefix, suffix) = platform()?;

    if !no_build {
        cargo_build(&root, &["--lib"], "the library")?;
    }
    let lib = target
        .join("release")
        .join(format!("{prefix}piston_lubrication{suffix}"));
    if !lib.is_file() {
        return Err(format!("{} is missing", lib.display()));
    }

    let generated = model_description_from(&lib)?;
    let xml_path = root.join("modelDescription.xml");
    let committed = std::fs::read_to_string(&xml_path).unwrap_or_default();
    if committed != generated {
        if write_xml {
            std::fs::write(&xml_path, &generated)
                .map_err(|e| format!("cannot write {}: {e}", xml_path.display()))?;
            println!("fmu-build: rewrote {}", xml_path.display());
        } else {
            return Err(format!(
                "{} differs from the binary's variable table; rerun with \
                 `cargo run --release -p fmu-build -- --write-model-description` and commit it",
                xml_path.display()
            ));
        }
    }

    let out_dir = target.join("fmu");
    std::fs::create_dir_all(&out_dir).map_err(|e| e.to_string())?;
    let fmu = out_dir.join(format!("{MODEL_IDENTIFIER}.fmu"));
    let binary = std::fs::read(&lib).map_err(|e| format!("{}: {e}", lib.display()))?;
    let entries: Vec<(String, Vec<u8>)> = vec![
        (
            "modelDescription.xml".into(),
            generated.clone().into_bytes(),
        ),
        (
            format!("binaries/{folder}/{MODEL_IDENTIFIER}{suffix}"),
            binary,
        ),
        (
            "documentation/index.html".into(),
            doc::index_html(&generated).into_bytes(),
        ),
        ("model.png".into(), icon::model_png()?),
    ];
    let mut entries = entries;
    entries.extend(resource_files(&root.join("resources"))?);
    write_zip(&fmu, &entries)?;
    if cross_check {
        write_cross_check(&root, &target, &fmu, no_build)?;
    }
    Ok(fmu)
}

/// The files of the repository's `resources/` folder (the reference engine's tables), as
/// `resources/<name>` entries of the FMU, sorted by name.
fn resource_files(dir: &Path) -> Result<Vec<(String, Vec<u8>)>, String> {
    let mut out = Vec::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    for entry in std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let path = entry.map_err(|e| e.to_string())?.path();
        if path.is_file() {
            let name = path
                .file_name()
                .and_then(|n| n.to_str())
                .ok_or_else(|| format!("{}: not a UTF-8 file name", path.display()))?;
            let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            out.push((format!("resources/{name}"), bytes));
        }
    }
    out.sort();
    Ok(out)
}

/// `cargo build --release -p piston-lubrication <what_args>` in the workspace root.
fn cargo_build(root: &Path, what_args: &[&str], what: &str) -> Result<(), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root)
        .args(["build", "--release", "-p", "piston-lubrication"])
        .args(what_args)
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("cargo build of {what} failed ({status})"));
    }
    Ok(())
}

/// Builds `piston` and runs `piston cross-check` on the packaged FMU.
fn write_cross_check(root: &Path, target: &Path, fmu: &Path, no_build: bool) -> Result<(), String> {
    if !no_build {
        cargo_build(root, &["--bin", "piston"], "piston")?;
    }
    let exe = target
        .join("release")
        .join(format!("piston{}", std::env::consts::EXE_SUFFIX));
    let status = Command::new(&exe)
        .current_dir(root)
        .arg("cross-check")
        .arg("--fmu")
        .arg(fmu)
        .arg("--out")
        .arg(target.join("cross-check"))
        .status()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    if !status.success() {
        return Err(format!("piston cross-check failed ({status})"));
    }
    Ok(())
}

/// Calls `piston_model_description_xml` in the built library.
fn model_description_from(lib: &Path) -> Result<String, String> {
    type Get = unsafe extern "C" fn() -> *mut std::os::raw::c_char;
    type Free = unsafe extern "C" fn(*mut std::os::raw::c_char);
    // SAFETY: our own library; the two symbols have exactly these signatures.
    unsafe {
        let l = libloading::Library::new(lib).map_err(|e| format!("{}: {e}", lib.display()))?;
        let get: libloading::Symbol<Get> = l
            .get(b"piston_model_description_xml")
            .map_err(|e| e.to_string())?;
        let free: libloading::Symbol<Free> = l
            .get(b"piston_free_model_description_xml")
            .map_err(|e| e.to_string())?;
        let p = get();
        if p.is_null() {
            return Err("the library returned no model description".into());
        }
        let s = std::ffi::CStr::from_ptr(p).to_string_lossy().into_owned();
        free(p);
        Ok(s)
    }
}

fn write_zip(path: &Path, entries: &[(String, Vec<u8>)]) -> Result<(), String> {
    let file = std::fs::File::create(path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in entries {
        let mode = if name.starts_with("binaries/") {
            0o755
        } else {
            0o644
        };
        zip.start_file(name.as_str(), opts.unix_permissions(mode))
            .map_err(|e| e.to_string())?;
        zip.write_all(bytes).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(())
}
