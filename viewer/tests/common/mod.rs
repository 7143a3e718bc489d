//! What the binary's end-to-end tests share: the `origami` command with a private
//! `XDG_RUNTIME_DIR` (mode 0700, as the spec asks), so Vulkan's Wayland probe stays quiet.

use assert_cmd::Command;
use std::path::PathBuf;
use std::process::Output;

/// The `origami` binary of this build.
pub fn origami() -> Command {
    let mut c = Command::cargo_bin("origami").unwrap();
    c.env("XDG_RUNTIME_DIR", xdg());
    c
}

/// A private runtime folder for this test process.
pub fn xdg() -> PathBuf {
    let d = std::env::temp_dir().join(format!("origami-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o700));
    }
    d
}

/// Asserts that a run of the binary succeeded, showing its stderr when it did not.
pub fn succeeded(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
