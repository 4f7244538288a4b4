//! The report's simulation section: the attack-free loop, the eavesdropper, replay, FDI and its
//! visibility, and the detection study under noise.

use super::blocks::{figure, opt_t, table};
use super::figures::attack_file;
use super::inputs::Ctx;
use crate::sim::detection::LoopDetection;
use crate::tables::fmt_num;
use crate::text::Number;
use std::fmt::Write as _;

/// The simulation, the attacks and the detection study.
pub(super) fn simulation_section(o: &mut String, c: &Ctx<'_>) {
    let i = c.i;
    let fig_of = |name: &str| c.figure(name);
    let _ = writeln!(o, "## Verification by simulation\n");
    match (i.sim, &i.sim_error) {
        (Some(sim), _) => {
            let _ = writeln!(
                o,
                "Fixed-step RK4 at dt = {} s over {} s; {}. The unprotected loop (plain estimator with gain L{}) runs beside the masked loop.\n",
                fmt_num(sim.dt),
                fmt_num(sim.t_end),
                match sim.receiver {
                    crate::sim::settings::Receiver::Exact =>
                        "the exact receiver: plant, mask, observer and eavesdropper integrated as one system, the received signal and the feedback evaluated at every stage, only noise, injections and replayed recordings held over a step, so without noise the estimation error falls to rounding",
                    crate::sim::settings::Receiver::Hold =>
                        "the held receiver ([simulation] receiver = \"hold\"): the received signal and the input held over each step, as a sampled receiver of this continuous design would, so the estimation error settles at a floor that grows with dt: a sampling effect, not the design's",
                },
                if sim.plain_gain_designed { " designed by chaosmask, decay rate 0.5" } else { " of the design" }
            );
            let n = &sim.no_attack;
            let e = &sim.eavesdrop;
            let mut rows = vec![
                vec![
                    "no attack: ||xbar - xhat|| initial -> final".into(),
                    format!("{} -> {}", fmt_num(n.initial_error), fmt_num(n.final_error)),
                ],
                vec!["no attack: settle time (below 1e-3 of initial)".into(), opt_t(n.settle_time)],
                vec!["the observer's guarantee".into(), n.guarantee()],
                vec![
                    "eavesdropper RMS error, last third, with / without mask".into(),
                    format!("{} / {} (ratio {})", fmt_num(e.rms_masked), fmt_num(e.rms_unmasked), fmt_num(e.ratio)),
                ],
            ];
            let label = |kind: &str, k: usize, n: usize| {
                if n > 1 { format!("{kind} {}", k + 1) } else { kind.to_string() }
            };
            for (k, rp) in sim.replay.iter().enumerate() {
                let name = label("replay", k, sim.replay.len());
                rows.push(vec![
                    format!(
                        "{name} over [{}, {}] s: max ||z|| with / without mask",
                        fmt_num(rp.window[0]),
                        fmt_num(rp.window[1])
                    ),
                    format!("{} / {}", fmt_num(rp.max_innovation_masked), fmt_num(rp.max_innovation_unmasked)),
                ]);
                rows.push(vec![
                    format!("{name}: first alarm z'z > {} with / without mask", fmt_num(rp.threshold)),
                    format!("{} / {}", opt_t(rp.alarm_time_masked), opt_t(rp.alarm_time_unmasked)),
                ]);
                rows.push(vec![
                    format!("{name}: share of the window in alarm, with / without mask"),
                    format!(
                        "{:.1} % / {:.1} %",
                        Number::of(100.0 * rp.alarm_fraction_masked),
                        Number::of(100.0 * rp.alarm_fraction_unmasked)
                    ),
                ]);
                let relock = |t: Option<f64>| {
                    t.map_or("still alarming at the window's end".into(), |t| format!("{} s", fmt_num(t)))
                };
                rows.push(vec![
                    format!("{name}: detector silent from (re-lock onto the replayed data), with / without mask"),
                    format!("{} / {}", relock(rp.relock_time_masked), relock(rp.relock_time_unmasked)),
                ]);
            }
            for (k, f) in sim.fdi.iter().enumerate() {
                let name = label("FDI", k, sim.fdi.len());
                rows.push(vec![
                    format!(
                        "{name} from {} s ({}): max ||dz|| with / without mask, M = {}",
                        fmt_num(f.window[0]),
                        f.signal,
                        fmt_num(f.m)
                    ),
                    format!(
                        "{} / {} ({})",
                        fmt_num(f.max_dz_masked),
                        fmt_num(f.max_dz_unmasked),
                        if f.exposed { "exposed" } else { "stealthy" }
                    ),
                ]);
                rows.push(vec![
                    format!("{name}: largest deviation of the unprotected estimate"),
                    fmt_num(f.estimate_deviation),
                ]);
                if k == 0 {
                    rows.push(vec![
                        "FDI visibility min_w sigma_min(T(jw)) at w*".into(),
                        format!("{} at {} rad/s", fmt_num(f.visibility), fmt_num(f.visibility_omega)),
                    ]);
                }
                let pm = |v: f64, se: Option<f64>| match se {
                    Some(se) => format!("{} +- {}", fmt_num(v), fmt_num(se)),
                    None => fmt_num(v),
                };
                rows.push(vec![
                    format!(
                        "{name}: worst-case sinusoid, predicted steady amplitude at w*: T(jw) / sampled loop / T(jw) with the mask's mean Jacobian over the measured window"
                    ),
                    format!(
                        "{} / {} / {}",
                        fmt_num(f.worst_case_predicted),
                        fmt_num(f.worst_case_predicted_sampled),
                        fmt_num(f.worst_case_predicted_mean_jacobian),
                    ),
                ]);
                rows.push(vec![
                    format!(
                        "{name}: worst-case sinusoid, simulated steady amplitude at w* (lock-in over whole periods after the transient, +- its standard error over blocks): linear regime / at M; peak over all frequencies at M"
                    ),
                    format!(
                        "{} / {}; {}",
                        pm(f.worst_case_linear_dz, f.worst_case_linear_dz_se),
                        pm(f.worst_case_steady_dz, f.worst_case_steady_dz_se),
                        fmt_num(f.worst_case_max_dz)
                    ),
                ]);
            }
            table(o, &["quantity", "value"], &rows);
            figure(o, fig_of("no_attack.svg"));
            figure(o, fig_of("eavesdrop.svg"));
            for k in 0..sim.replay.len() {
                figure(o, fig_of(&attack_file("replay", k)));
            }
            for k in 0..sim.fdi.len() {
                figure(o, fig_of(&attack_file("fdi", k)));
            }
            if let Some(f) = sim.fdi.first() {
                let _ = writeln!(
                    o,
                    "An attacker who puts phi_a at w* = {} rad/s along the direction above is as stealthy as without the mask: the masked innovation difference is {} times the attack's size there. The mask exposes an FDI only in the frequencies and directions where sigma(T(jw)) > 1.\n",
                    fmt_num(f.visibility_omega),
                    fmt_num(f.visibility)
                );
            }
            figure(o, fig_of("visibility.svg"));
            if let Some(det) = &sim.detection {
                let _ = writeln!(o, "### Detection under sensor noise\n");
                let _ = writeln!(
                    o,
                    "White Gaussian noise of std {} on the transmitted signal; {} runs per set; nu calibrated per loop for a false-alarm probability of {} per window on attack-free runs, measured on an independent set.\n",
                    fmt_num(det.noise_std),
                    det.runs,
                    fmt_num(det.target_false_alarm)
                );
                if let Some(c) = &det.cusum {
                    let _ = writeln!(
                        o,
                        "Beside chi-square, a CUSUM detector on the normalised innovation (docs/method.md §7.8): S_k = max(0, S_(k-1) + z_k' W z_k - b) from 0 at each window's start, W the inverse of each loop's attack-free innovation covariance measured on a pilot run ({} samples), bias b = {}; its threshold tau is calibrated for the same false-alarm probability per window, on the same runs.\n",
                        c.pilot_samples,
                        fmt_num(c.bias)
                    );
                }
                let mut rows = Vec::new();
                let named: Vec<(String, &crate::sim::detection::AttackDetection)> =
                    [("replay", &det.replay), ("FDI", &det.fdi)]
                        .into_iter()
                        .flat_map(|(kind, v)| v.iter().enumerate().map(move |(k, a)| (label(kind, k, v.len()), a)))
                        .collect();
                let row = |label: String, ad: &crate::sim::detection::AttackDetection, l: &LoopDetection| {
                    vec![
                        label,
                        format!("[{}, {}] s", fmt_num(ad.window[0]), fmt_num(ad.window[1])),
                        fmt_num(l.threshold),
                        fmt_num(l.rate),
                        opt_t(l.delay),
                        fmt_num(l.roc.auc),
                        format!(
                            "{} [{}, {}]",
                            fmt_num(l.false_alarm),
                            fmt_num(l.false_alarm_ci[0]),
                            fmt_num(l.false_alarm_ci[1])
                        ),
                    ]
                };
                // Each loop with both detectors: (loop name, chi-square, CUSUM).
                type Loops<'a> = [(&'static str, &'a LoopDetection, Option<&'a LoopDetection>); 2];
                let mut push = |what: String, ad, loops: Loops<'_>| {
                    for (lname, chi, cusum) in loops {
                        rows.push(row(format!("{what}, {lname}, chi-square"), ad, chi));
                        if let Some(c) = cusum {
                            rows.push(row(format!("{what}, {lname}, CUSUM"), ad, c));
                        }
                    }
                };
                for (name, ad) in &named {
                    push(
                        name.clone(),
                        ad,
                        [
                            ("with mask", &ad.masked, ad.cusum_masked.as_ref()),
                            ("without", &ad.unmasked, ad.cusum_unmasked.as_ref()),
                        ],
                    );
                    if let Some(st) = &ad.stealth {
                        let sized = std::iter::once(("design's direction", &st.design))
                            .chain(st.against_both.as_ref().map(|b| ("design's direction against both detectors", b)))
                            .chain(st.worst_case.as_ref().map(|w| ("worst-case sinusoid", &w.sized)));
                        for (which, z) in sized {
                            push(
                                format!("{name}, {which} at the stealthy M = {}", fmt_num(z.m)),
                                ad,
                                [
                                    ("with mask", &z.masked, z.cusum_masked.as_ref()),
                                    ("without", &z.unprotected, z.cusum_unprotected.as_ref()),
                                ],
                            );
                        }
                    }
                }
                for (name, ad) in det.fdi.iter().enumerate().map(|(k, a)| (label("FDI", k, det.fdi.len()), a)) {
                    if let Some(st) = &ad.stealth {
                        let z = &st.design;
                        let _ = writeln!(
                            o,
                            "{name} sized against the unprotected chi-square detector (docs/method.md §7.8): at the design's M = {} the unprotected detector alarms in {} of the runs, {}; the largest M whose unprotected alarm rate stays within the false-alarm interval [{}, {}] is M = {}. At that M the unprotected detector alarms in {} of the runs and the masked one in {} (mean delay {}).",
                            fmt_num(st.design_m),
                            fmt_num(z.unprotected_rate_at_design_m),
                            if z.unprotected_rate_at_design_m > st.false_alarm_ci[1] {
                                "above the false-alarm interval, so the attack is not stealthy there"
                            } else {
                                "within the false-alarm interval, so it is stealthy there already"
                            },
                            fmt_num(st.false_alarm_ci[0]),
                            fmt_num(st.false_alarm_ci[1]),
                            fmt_num(z.m),
                            fmt_num(z.unprotected.rate),
                            fmt_num(z.masked.rate),
                            opt_t(z.masked.delay)
                        );
                        if let Some(b) = &st.against_both {
                            let _ = writeln!(
                                o,
                                "An attacker who knows the CUSUM detector too sizes the same signal against both unprotected detectors: M = {}; the unprotected detectors alarm in {} (chi-square) and {} (CUSUM) of the runs, the masked ones in {} and {} (mean delay {}).",
                                fmt_num(b.m),
                                fmt_num(b.unprotected.rate),
                                b.cusum_unprotected.as_ref().map_or("-".into(), |l| fmt_num(l.rate)),
                                fmt_num(b.masked.rate),
                                b.cusum_masked.as_ref().map_or("-".into(), |l| fmt_num(l.rate)),
                                opt_t(b.masked.delay)
                            );
                        }
                        if let Some(w) = &st.worst_case {
                            let _ = writeln!(
                                o,
                                "The worst-case sinusoid of the visibility analysis (w* = {} rad/s, the direction above), sized the same way: M = {}; the unprotected detector alarms in {} of the runs and the masked one in {} (mean delay {}).",
                                fmt_num(w.omega),
                                fmt_num(w.sized.m),
                                fmt_num(w.sized.unprotected.rate),
                                fmt_num(w.sized.masked.rate),
                                opt_t(w.sized.masked.delay)
                            );
                        }
                        let _ = writeln!(o);
                    }
                }
                table(
                    o,
                    &[
                        "attack, loop, detector",
                        "window",
                        "threshold (nu or tau)",
                        "detection rate",
                        "mean delay",
                        "AUC",
                        "measured false alarm [95 % CI]",
                    ],
                    &rows,
                );
                figure(o, fig_of("roc.svg"));
                figure(o, fig_of("roc_stealthy.svg"));
            }
        }
        (None, Some(e)) => {
            let _ = writeln!(o, "No simulation: {}.\n", crate::text::markdown_inline(&e.to_string()));
        }
        (None, None) => {
            let _ = writeln!(o, "No simulation was run.\n");
        }
    }
}
