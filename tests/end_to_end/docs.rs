//! The reference pages cannot go stale: `docs/cli.md` holds every command's `--help` exactly
//! as the binary prints it, `docs/parameters.md` lists every parameter key the code has and no
//! other, and the README's layout table lists every top-level module and nothing else.
//! `ITX_BLESS_DOCS=1` rewrites the help blocks of `docs/cli.md` from the binary.

use std::collections::BTreeSet;
use std::process::Command;

use interaction_transformer::box_fit::BoxFitConfig;
use interaction_transformer::config::PerceptionConfig;
use interaction_transformer::node::{MapParams, NodeConfig};
use interaction_transformer::tracking::TrackerConfig;
use interaction_transformer::train::{ModelParams, TrainParams};
use serde_json::Value;

use crate::support::repo_root;

fn help(command: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_itx"))
        .args(command)
        .arg("--help")
        .output()
        .expect("run itx");
    assert!(output.status.success(), "itx {command:?} --help failed");
    String::from_utf8(output.stdout).expect("UTF-8 help")
}

/// Every command path (`[]`, `["info"]`, `["convert", "nuscenes"]`, …), from the help texts.
fn commands() -> Vec<Vec<String>> {
    let mut found = vec![Vec::new()];
    let mut next = 0;
    while next < found.len() {
        let path = found[next].clone();
        next += 1;
        let args: Vec<&str> = path.iter().map(String::as_str).collect();
        let text = help(&args);
        let Some(list) = text.split("\nCommands:\n").nth(1) else {
            continue;
        };
        for line in list.lines().take_while(|l| l.starts_with("  ")) {
            let name = line.split_whitespace().next().unwrap_or_default();
            if name != "help" {
                found.push(path.iter().cloned().chain([name.to_owned()]).collect());
            }
        }
    }
    found
}

fn marker(path: &[String]) -> String {
    let mut words = vec!["itx".to_owned()];
    words.extend_from_slice(path);
    format!("<!-- {} --help -->\n```text\n", words.join(" "))
}

#[test]
fn the_command_reference_holds_every_commands_help() {
    let file = repo_root().join("docs/cli.md");
    let mut doc = std::fs::read_to_string(&file).unwrap();
    let bless = std::env::var_os("ITX_BLESS_DOCS").is_some();
    let mut stale = Vec::new();
    for path in commands() {
        let marker = marker(&path);
        let args: Vec<&str> = path.iter().map(String::as_str).collect();
        let actual = help(&args);
        let Some(at) = doc.find(&marker) else {
            stale.push(format!("docs/cli.md has no section ending in {marker:?}"));
            continue;
        };
        let start = at + marker.len();
        let end = start
            + doc[start..]
                .find("```\n")
                .expect("the help block is closed");
        if doc[start..end] != actual {
            if bless {
                doc.replace_range(start..end, &actual);
            } else {
                stale.push(format!("itx {args:?} --help differs from docs/cli.md"));
            }
        }
    }
    if bless {
        std::fs::write(&file, &doc).unwrap();
    }
    assert!(
        stale.is_empty(),
        "{stale:#?}\n(ITX_BLESS_DOCS=1 cargo test --test end_to_end docs rewrites the help blocks)"
    );
}

/// Dotted keys of a section's defaults (`bev.grid.x_min_m`, …).
fn keys(prefix: &str, value: &Value, out: &mut BTreeSet<String>) {
    match value {
        Value::Object(map) => {
            for (key, value) in map {
                keys(&format!("{prefix}.{key}"), value, out);
            }
        }
        _ => {
            out.insert(prefix.to_owned());
        }
    }
}

#[test]
fn the_parameter_reference_lists_every_key_and_no_other() {
    let mut code = BTreeSet::new();
    let perception = serde_json::to_value(PerceptionConfig::default()).unwrap();
    keys("bev", &perception["bev"], &mut code);
    keys("sweeps", &perception["sweeps"], &mut code);
    keys(
        "node",
        &serde_json::to_value(NodeConfig::default()).unwrap(),
        &mut code,
    );
    keys(
        "box_fit",
        &serde_json::to_value(BoxFitConfig::default()).unwrap(),
        &mut code,
    );
    keys(
        "tracker",
        &serde_json::to_value(TrackerConfig::default()).unwrap(),
        &mut code,
    );
    keys(
        "map",
        &serde_json::to_value(MapParams::default()).unwrap(),
        &mut code,
    );
    keys(
        "model",
        &serde_json::to_value(ModelParams::default()).unwrap(),
        &mut code,
    );
    keys(
        "train",
        &serde_json::to_value(TrainParams::default()).unwrap(),
        &mut code,
    );
    let doc = std::fs::read_to_string(repo_root().join("docs/parameters.md")).unwrap();
    let documented: BTreeSet<String> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .filter(|k| k.contains('.'))
        .map(str::to_owned)
        .collect();
    assert_eq!(
        documented.difference(&code).collect::<Vec<_>>(),
        Vec::<&String>::new(),
        "documented but not in the code"
    );
    assert_eq!(
        code.difference(&documented).collect::<Vec<_>>(),
        Vec::<&String>::new(),
        "in the code but not documented"
    );
}

#[test]
fn the_readme_layout_lists_every_top_level_module_and_nothing_else() {
    let src = repo_root().join("src");
    let mut modules = BTreeSet::new();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_owned();
        if path.is_dir() {
            modules.insert(format!("src/{name}/"));
        } else if name.ends_with(".rs") && name != "lib.rs" {
            modules.insert(format!("src/{name}"));
        }
    }
    let readme = std::fs::read_to_string(repo_root().join("README.md")).unwrap();
    let layout = readme.split("## Layout").nth(1).expect("a Layout section");
    let listed: BTreeSet<String> = layout
        .lines()
        .take_while(|l| !l.starts_with("## "))
        .filter_map(|l| l.strip_prefix("| "))
        .flat_map(|l| {
            l.split(" | ")
                .next()
                .unwrap_or_default()
                .split(", ")
                .map(str::to_owned)
                .collect::<Vec<_>>()
        })
        .filter_map(|cell| cell.strip_prefix('`')?.strip_suffix('`').map(str::to_owned))
        .filter(|p| p.starts_with("src/"))
        .collect();
    assert_eq!(listed, modules, "README layout table vs src/");
    for path in layout.lines().filter_map(|l| l.strip_prefix("| `")) {
        let path = path.split('`').next().unwrap();
        assert!(
            repo_root().join(path).exists(),
            "README layout lists {path}, which does not exist"
        );
    }
}
