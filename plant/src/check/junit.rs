//! JUnit XML of a check run (quick-junit): one test suite, one test case per scenario, named by
//! the scenario's `name`, its file as class name; a failure's message lists what failed with
//! the measured values, the test case's output has every expectation line and the `[bench]`
//! figures (a `[bench]` limit exceeded is a failure like an expectation; a bench that could not
//! run, an error).

use super::run::ScenarioOutcome;
use super::scenario::Scenario;
use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
use std::time::Duration;

/// The JUnit XML of `runs` (scenario and its outcome, in order).
pub fn junit_xml(
    runs: &[(&Scenario, &ScenarioOutcome)],
) -> Result<String, quick_junit::SerializeError> {
    let mut suite = TestSuite::new("crane-plant check");
    let mut total = 0.0;
    for (s, o) in runs {
        let status = if o.passed() {
            TestCaseStatus::success()
        } else {
            let mut st = TestCaseStatus::non_success(if o.errors.is_empty() {
                NonSuccessKind::Failure
            } else {
                NonSuccessKind::Error
            });
            let failures = o.failures();
            st.set_message(failures.join("; "));
            st.set_description(failures.join("\n"));
            st
        };
        let mut case = TestCase::new(s.name.clone(), status);
        case.set_classname(s.path.display().to_string());
        case.set_time(Duration::from_secs_f64(o.wall_s.max(0.0)));
        let limits = o.bench.iter().filter(|b| b.max_us.is_some()).count();
        case.set_assertions(o.results.len() + limits);
        let mut lines = o.lines();
        lines.extend(o.errors.iter().map(|e| format!("ERROR {e}")));
        lines.extend(o.notes.iter().map(|n| format!("NOTE {n}")));
        case.set_system_out(lines.join("\n"));
        suite.add_test_case(case);
        total += o.wall_s.max(0.0);
    }
    suite.set_time(Duration::from_secs_f64(total));
    let mut report = Report::new("crane-plant check");
    report.add_test_suite(suite);
    report.to_string()
}
