//! Every relative link in README.md and docs/ resolves to a file or folder of the repo, so a
//! user who clones it never meets a dead link.

use std::path::{Path, PathBuf};

/// The markdown files a user reads: README.md and every `.md` under docs/.
fn documents(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![root.join("README.md"), root.join("vendor/README.md")];
    let mut dirs = vec![root.join("docs")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    out
}

/// Targets of inline links `[text](target)`, without `#fragment`; web and mail links left out.
fn relative_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].split('#').next().unwrap_or("").trim();
        let external = ["http://", "https://", "mailto:"]
            .iter()
            .any(|s| target.starts_with(s));
        if !target.is_empty() && !external {
            out.push(target.to_string());
        }
        rest = &rest[end..];
    }
    out
}

#[test]
fn every_relative_link_in_readme_and_docs_resolves_inside_the_repo() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root_abs = root.canonicalize().unwrap();
    let mut dead = Vec::new();
    let docs = documents(root);
    assert!(docs.len() > 2, "README.md and docs/*.md are there");
    for doc in &docs {
        let text = std::fs::read_to_string(doc).unwrap();
        for target in relative_targets(&text) {
            let p = doc.parent().unwrap().join(&target);
            let inside = p.canonicalize().is_ok_and(|abs| abs.starts_with(&root_abs));
            if !inside {
                dead.push(format!("{}: {target}", doc.display()));
            }
        }
    }
    assert!(
        dead.is_empty(),
        "dead or outside links:\n{}",
        dead.join("\n")
    );
}

#[test]
fn the_link_scanner_finds_inline_links_and_skips_web_ones() {
    let found = relative_targets("see [a](docs/a.md#x), [b](https://x.org) and [c](../c)");
    assert_eq!(found, ["docs/a.md", "../c"]);
}
