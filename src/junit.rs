//! Presentation: the CI gate's results as a JUnit XML document (one test case per design) for CI
//! servers.

use crate::check::{CheckResult, Verdict};
use crate::text::xml;

/// A JUnit XML document (one test case per design) for CI servers.
pub fn junit(results: &[CheckResult]) -> String {
    let failures = results.iter().filter(|r| r.verdict == Verdict::Fail).count();
    let errors = results.iter().filter(|r| r.verdict == Verdict::Invalid).count();
    let time: f64 = results.iter().map(|r| r.seconds).sum();
    let mut o = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    o.push_str(&format!(
        "<testsuites name=\"chaosmask check\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\" time=\"{time:.3}\">\n",
        results.len()
    ));
    o.push_str(&format!(
        "  <testsuite name=\"chaosmask check\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\" skipped=\"0\" time=\"{time:.3}\">\n",
        results.len()
    ));
    for r in results {
        o.push_str(&format!(
            "    <testcase classname=\"chaosmask.check\" name=\"{}\" file=\"{}\" time=\"{:.3}\">\n",
            xml(&r.design),
            xml(&r.path.display().to_string()),
            r.seconds
        ));
        match r.verdict {
            Verdict::Pass => {}
            Verdict::Fail => o.push_str(&format!(
                "      <failure message=\"{}\" type=\"requirement\">{}</failure>\n",
                xml(r.failures.first().map_or("", String::as_str)),
                xml(&r.failures.join("\n"))
            )),
            Verdict::Invalid => o.push_str(&format!(
                "      <error message=\"{}\" type=\"invalid design\">{}</error>\n",
                xml(r.failures.first().map_or("", String::as_str)),
                xml(&r.failures.join("\n"))
            )),
        }
        o.push_str(&format!("      <system-out>{}</system-out>\n", xml(&r.details.join("\n"))));
        o.push_str("    </testcase>\n");
    }
    o.push_str("  </testsuite>\n</testsuites>\n");
    o
}
