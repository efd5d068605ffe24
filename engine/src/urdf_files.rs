//! A URDF file and the mesh files it names, read for a run: the text made lenient where exported
//! files are sloppy (`body::urdf_text`), each collision mesh (or visual mesh, on a link without
//! collision geometry) found and parsed (`body::mesh`).
//!
//! Where a mesh is looked for: `package://PKG/REST` (and Gazebo's `model://`) in every package
//! directory given — `[robot] package_path` of the scenario, `--package-path DIR` of the command,
//! then `ROS_PACKAGE_PATH` — as `DIR/PKG/REST`, or `DIR/REST` when `DIR` is itself named `PKG`;
//! then in the folders above the URDF that are named `PKG` (the usual `PKG/urdf/robot.urdf`
//! beside `PKG/meshes/…`) or that hold a folder `PKG` (the URDF's own folder included: exported
//! models often ship `robot.urdf` beside `PKG/meshes/…`; a ROS workspace's `src/` holds the
//! packages side by side). `file://ABS` is that path; anything else is relative to the URDF's
//! folder. A mesh that is missing, too large, truncated or not a mesh is a one-line error naming
//! the URDF's line and, for a path that resolves nowhere, every place searched.

use std::path::{Path, PathBuf};

use body::mesh::{MAX_MESH_BYTES, parse_mesh};
use body::{BodyError, Robot};

use crate::CliError;

/// The package directories of `ROS_PACKAGE_PATH` (colon-separated), in order.
pub fn ros_package_path() -> Vec<PathBuf> {
    std::env::var_os("ROS_PACKAGE_PATH")
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default()
}

/// Read the robot of URDF file `path`, its meshes looked for in `package_paths` (see the module
/// doc); the leniencies applied are logged once each as warnings.
pub fn load_urdf(path: &Path, package_paths: &[PathBuf]) -> Result<Robot, CliError> {
    let raw = files::config::read_text(path)?;
    let (text, warnings) = body::urdf_text::lenient(&raw);
    for w in &warnings {
        warn_once(path, w);
    }
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let at = |filename: &str| match line_of(&raw, filename) {
        Some(l) => format!("{}:{l}", path.display()),
        None => path.display().to_string(),
    };
    let robot = body::urdf::robot_from_urdf_noted(&text, |filename, scale| {
        let file = resolve(filename, &dir, package_paths)
            .map_err(|e| BodyError::Urdf(format!("{}: {e}", at(filename))))?;
        let bytes =
            read_bounded(&file).map_err(|e| BodyError::Urdf(format!("{}: {e}", at(filename))))?;
        let name = file.display().to_string();
        parse_mesh(&name, &bytes, scale)
            .map(Some)
            .map_err(|e| BodyError::Urdf(format!("{}: {e}", at(filename))))
    });
    let (robot, notes) = robot.map_err(|e| match e {
        // a mesh's error already names the file and line
        BodyError::Urdf(m) if m.starts_with(&path.display().to_string()) => CliError::input(m),
        e => CliError::input(format!("{}: {e}", path.display())),
    })?;
    for n in &notes {
        warn_once(path, n);
    }
    Ok(robot)
}

/// Log `warning` about URDF `path` unless this process has already: a run loads its robot more
/// than once (the robot side's model, the world's robot), and a leniency is news only once.
fn warn_once(path: &Path, warning: &str) {
    static SAID: std::sync::Mutex<std::collections::BTreeSet<(PathBuf, String)>> =
        std::sync::Mutex::new(std::collections::BTreeSet::new());
    let key = (
        std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        warning.to_string(),
    );
    let first = SAID.lock().map(|mut s| s.insert(key)).unwrap_or(true);
    if first {
        tracing::warn!(target: "hexskin::urdf", "{}: {warning}", path.display());
    }
}

/// The 1-based line of the first `filename="NAME"` (or `'NAME'`) in `text`.
fn line_of(text: &str, name: &str) -> Option<usize> {
    let at = text
        .find(&format!("\"{name}\""))
        .or_else(|| text.find(&format!("'{name}'")))?;
    Some(text[..at].matches('\n').count() + 1)
}

/// Where the mesh `filename` of a URDF in `dir` is (see the module doc).
pub fn resolve(filename: &str, dir: &Path, package_paths: &[PathBuf]) -> Result<PathBuf, String> {
    let package = filename
        .strip_prefix("package://")
        .or_else(|| filename.strip_prefix("model://"));
    let Some(rest) = package else {
        let p = match filename.strip_prefix("file://") {
            Some(abs) => PathBuf::from(abs),
            None if Path::new(filename).is_absolute() => PathBuf::from(filename),
            None => dir.join(filename),
        };
        return if p.is_file() {
            Ok(p)
        } else {
            Err(format!(
                "mesh `{filename}` not found (looked at {})",
                p.display()
            ))
        };
    };
    let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
    let mut tried: Vec<PathBuf> = Vec::new();
    for d in package_paths {
        tried.push(d.join(pkg).join(rel));
        if d.file_name().is_some_and(|n| n == pkg) {
            tried.push(d.join(rel));
        }
    }
    for a in dir.ancestors().take(6) {
        if a.file_name().is_some_and(|n| n == pkg) {
            tried.push(a.join(rel));
        }
        // the package beside the URDF or in a folder above it (a workspace's `src/`)
        tried.push(a.join(pkg).join(rel));
    }
    if let Some(found) = tried.iter().find(|p| p.is_file()) {
        return Ok(found.clone());
    }
    let searched: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
    let searched = if searched.is_empty() {
        "searched nothing".to_string()
    } else {
        format!("searched {}", searched.join(", "))
    };
    Err(format!(
        "`{filename}` resolves nowhere: package `{pkg}` is not in the package paths \
         (--package-path, [robot] package_path, ROS_PACKAGE_PATH) nor above the URDF; {searched}"
    ))
}

fn read_bounded(file: &Path) -> Result<Vec<u8>, String> {
    let len = std::fs::metadata(file)
        .map_err(|e| format!("{}: {e}", file.display()))?
        .len();
    if len > MAX_MESH_BYTES {
        return Err(format!(
            "{}: {len} bytes, more than the {MAX_MESH_BYTES} a mesh may have",
            file.display()
        ));
    }
    std::fs::read(file).map_err(|e| format!("{}: {e}", file.display()))
}
