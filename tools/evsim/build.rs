// EVSIM_VERSION (for `evsim --version`): the crate version, plus `git describe` of the
// checkout when there is one, rebuilt when HEAD moves (only files that exist are watched:
// cargo reruns a build script every time for a missing one).
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (out.status.success() && !text.is_empty()).then_some(text)
}

fn main() {
    let version = env!("CARGO_PKG_VERSION");
    let describe = git(&["describe", "--always", "--tags"]);
    let mut watched = vec![git(&["rev-parse", "--git-path", "HEAD"])];
    if let Some(head_ref) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watched.push(git(&["rev-parse", "--git-path", &head_ref]));
    }
    for path in watched.into_iter().flatten() {
        if std::path::Path::new(&path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    match describe {
        Some(d) => println!("cargo:rustc-env=EVSIM_VERSION={version} (git {d})"),
        None => println!("cargo:rustc-env=EVSIM_VERSION={version}"),
    }
}
