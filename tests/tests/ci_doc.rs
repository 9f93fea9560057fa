//! docs/ci.md's GitHub Actions workflow and GitLab job are what `.ci/run` itself runs: every
//! command between `# >>> check steps` and `# <<< check steps` in `.ci/run` is a step, word
//! for word, of the shell block, the workflow and the job in docs/ci.md, in the same order.

use std::path::Path;

fn read(rel: &str) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    std::fs::read_to_string(root.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The commands of `.ci/run`'s check steps (comments and blank lines left out).
fn ci_steps() -> Vec<String> {
    let run = read(".ci/run");
    let start = run
        .find("# >>> check steps")
        .expect("start marker in .ci/run");
    let end = run
        .find("# <<< check steps")
        .expect("end marker in .ci/run");
    let steps: Vec<String> = run[start..end]
        .lines()
        .skip(1)
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect();
    assert!(
        steps.iter().any(|s| s.contains("crane-plant check")),
        "{steps:?}"
    );
    steps
}

/// The fenced blocks of docs/ci.md with the given language tag.
fn blocks(doc: &str, lang: &str) -> Vec<String> {
    let fence = format!("```{lang}\n");
    doc.split(&fence)
        .skip(1)
        .map(|b| b.split("```").next().unwrap_or_default().to_string())
        .collect()
}

/// `steps` occur in `text`, each as a whole (trimmed) line after `strip`, in order.
fn in_order(steps: &[String], text: &str, strip: &str, what: &str) {
    let lines: Vec<&str> = text
        .lines()
        .map(|l| {
            let l = l.trim();
            let l = l.strip_prefix(strip).unwrap_or(l);
            l.strip_prefix("run: ").unwrap_or(l).trim()
        })
        .collect();
    let mut at = 0;
    for s in steps {
        match lines[at..].iter().position(|l| l == s) {
            Some(k) => at += k + 1,
            None => panic!("{what}: step `{s}` of .ci/run missing (or out of order)"),
        }
    }
}

#[test]
fn the_documented_ci_workflows_run_the_steps_of_ci_run() {
    let steps = ci_steps();
    let doc = read("docs/ci.md");
    let sh = blocks(&doc, "sh");
    in_order(&steps, &sh[0], "", "docs/ci.md shell block");
    let yaml = blocks(&doc, "yaml");
    let github = yaml
        .iter()
        .find(|b| b.contains("runs-on:"))
        .expect("workflow");
    in_order(&steps, github, "", "docs/ci.md GitHub Actions workflow");
    assert!(github.contains("report_paths: check-results/junit.xml"));
    let gitlab = yaml
        .iter()
        .find(|b| b.contains("reports:"))
        .expect("GitLab job");
    in_order(&steps, gitlab, "- ", "docs/ci.md GitLab job");
    assert!(gitlab.contains("junit: check-results/junit.xml"));
}
