//! `ashade conform`: the conformance suite run against a chosen device, deqp-vk style: one
//! status line per case, the images of each failure, a JUnit report.

use std::path::Path;
use std::time::Instant;

use anyhow::Context as _;
use ashade::conform::{cases, Case, Status};
use ashade::Renderer;
use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};

use super::args::ConformArgs;
use super::render::{renderer_desc, validation_clean};

/// The cases `args` selects: by --filter (a glob over the names) and --samples.
fn selected(args: &ConformArgs) -> anyhow::Result<Vec<Case>> {
    let pattern = match &args.filter {
        Some(f) => Some(
            glob::Pattern::new(f)
                .map_err(|e| ashade::Error::limit("--filter", format!("{f:?}"), format!("a glob ({e})")))?,
        ),
        None => None,
    };
    let chosen: Vec<Case> = cases()
        .into_iter()
        .filter(|c| pattern.as_ref().is_none_or(|p| p.matches(&c.name)))
        .filter(|c| args.samples.is_empty() || args.samples.contains(&c.samples()))
        .collect();
    if chosen.is_empty() {
        let mut given = Vec::new();
        if let Some(f) = &args.filter {
            given.push(format!("--filter {f:?}"));
        }
        if !args.samples.is_empty() {
            given.push(format!("--samples {:?}", args.samples));
        }
        return Err(ashade::Error::limit(
            "the case selection",
            given.join(" "),
            "at least one case; none matches (see ashade conform --list)",
        )
        .into());
    }
    Ok(chosen)
}

/// Runs the selected cases; returns the exit code (0: all Pass or NotSupported, 3: a Fail).
pub fn conform(args: &ConformArgs) -> anyhow::Result<u8> {
    let chosen = selected(args)?;
    if args.list {
        for c in &chosen {
            say!("{}", c.name);
        }
        return Ok(0);
    }
    let started = Instant::now();
    let mut renderer = Renderer::new(&renderer_desc(args.device.as_deref(), args.validation))?;
    let log = renderer.validation_log();
    say!("{}", header(&renderer));
    let (mut report_cases, mut counts) = (Vec::new(), [0usize; 3]);
    // The case whose bias lies nearest its bound: how much room the device leaves.
    let mut tightest: Option<(f64, &str)> = None;
    for case in &chosen {
        let outcome = case.run(&mut renderer).with_context(|| format!("case {}", case.name))?;
        let (word, k) = match outcome.status {
            Status::Pass => ("Pass", 0),
            Status::Fail => ("Fail", 1),
            Status::NotSupported => ("NotSupported", 2),
        };
        counts[k] += 1;
        if let Some(m) = outcome.bias_margin {
            if tightest.is_none_or(|(t, _)| m < t) {
                tightest = Some((m, case.name.as_str()));
            }
        }
        let mut line = format!("{} ... {word} ({})", case.name, outcome.detail);
        if let Some(images) = &outcome.images {
            std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
            let mut written = Vec::new();
            for (suffix, img) in ["expected", "actual", "difference"].iter().zip(images) {
                let path = args.out.join(format!("{}-{suffix}.png", case.name));
                ashade::Frame::from_rgb8(img).save_png(&path)?;
                written.push(path.display().to_string());
            }
            line += &format!(
                "\n    tolerance: {}\n    images: {}",
                case.tolerance(),
                written.join(" ")
            );
        }
        say!("{line}");
        report_cases.push(junit_case(case, word, &outcome));
    }
    drop(renderer);
    validation_clean(&log)?;
    let took = started.elapsed();
    say!(
        "{} cases: {} Pass, {} Fail, {} NotSupported in {:.1} s",
        chosen.len(),
        counts[0],
        counts[1],
        counts[2],
        took.as_secs_f64()
    );
    if let Some((margin, name)) = tightest {
        say!("tile bias: the nearest to its bound lies {margin:+.2}/255 inside it ({name})");
    }
    if let Some(path) = &args.junit {
        write_junit(path, report_cases, took)?;
        say!("wrote {}", path.display());
    }
    Ok(if counts[1] > 0 { 3 } else { 0 })
}

/// The device and the limits the tolerances rest on.
fn header(r: &Renderer) -> String {
    let info = r.device().info();
    let l = r.device().limits();
    let t = ashade::conform::IMAGE_TOLERANCE;
    let samples: Vec<String> = r.supported_sample_counts().iter().map(|n| n.to_string()).collect();
    format!(
        "device: {info}\nlimits: subPixelPrecisionBits {}, subTexelPrecisionBits {}, \
         mipmapPrecisionBits {}, viewportSubPixelBits {}, sample counts {} (standardSampleLocations \
         {}), strictLines {}, lineWidthRange {:?}\ntolerances: {}/255 within {} px and FLIP mean <= \
         {} against the f64 reference (MSAA: against the exact sphere; see docs/conformance.md)",
        l.sub_pixel_precision_bits,
        l.sub_texel_precision_bits,
        l.mipmap_precision_bits,
        l.viewport_sub_pixel_bits,
        samples.join(", "),
        l.standard_sample_locations != 0,
        l.strict_lines != 0,
        l.line_width_range,
        t.threshold,
        t.deviation,
        t.flip,
    )
}

fn junit_case(case: &Case, word: &str, outcome: &ashade::conform::Outcome) -> TestCase {
    let status = match outcome.status {
        Status::Pass => TestCaseStatus::success(),
        Status::Fail => {
            let mut s = TestCaseStatus::non_success(NonSuccessKind::Failure);
            s.set_message(format!("{} (tolerance: {})", outcome.detail, case.tolerance()));
            s.set_type(word);
            s
        }
        Status::NotSupported => {
            let mut s = TestCaseStatus::skipped();
            s.set_message(outcome.detail.clone());
            s.set_type(word);
            s
        }
    };
    let mut t = TestCase::new(case.name.clone(), status);
    t.set_classname(case.name.split('.').next().unwrap_or("conform"));
    t.set_time(outcome.time);
    if outcome.status == Status::Pass {
        t.set_system_out(outcome.detail.clone());
    }
    t
}

/// Writes the JUnit XML whole or not at all (a temporary file renamed into place).
fn write_junit(path: &Path, cases: Vec<TestCase>, took: std::time::Duration) -> anyhow::Result<()> {
    let mut suite = TestSuite::new("ashade conform");
    suite.add_test_cases(cases);
    suite.set_time(took);
    let mut report = Report::new("ashade");
    report.add_test_suite(suite);
    report.set_time(took);
    let xml = report.to_string().context("serialising the JUnit report")?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir).with_context(|| format!("writing {}", path.display()))?;
    std::io::Write::write_all(&mut tmp, xml.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    tmp.persist(path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
