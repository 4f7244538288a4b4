//! The design file's `[protocol]` section: the continuous protocol (the default) or the digital
//! one, whose sensor map is one step of an integrator of the mask at the network's sample period
//! (docs/design-file.md, docs/method.md §12).

use super::DesignError;
use super::model::{DigitalProtocol, Protocol};
use super::reader::{Num, Table, shown};
use crate::numerics::expm::zoh;
use crate::poly::map::Integrator;
use crate::text::Number;
use faer::MatRef;

/// `[protocol]`; the plant `(a, b)` is sampled at load time so that a sample time whose
/// exponential overflows is refused here. A map mask (`map_mask`) has no integrator; a mask
/// with elementary functions (`elementary`) has only the Euler step, whose expansion is exact.
pub(super) fn protocol(
    t: &Table<'_>,
    (a, b): (MatRef<'_, f64>, MatRef<'_, f64>),
    map_mask: bool,
    elementary: bool,
) -> Result<Protocol, DesignError> {
    let kind = match t.get("kind") {
        Some(i) => i.as_str()?,
        None => "continuous",
    };
    let out = match kind {
        "continuous" => {
            t.finish(&["kind"])?;
            Protocol::Continuous
        }
        "digital" => {
            let sample_time = t.req("sample_time", "the sample period h in seconds")?;
            let h = sample_time.as_num(Num::Positive)?;
            if let Err(e) = zoh(a, b, h) {
                return Err(sample_time.err(format!(
                    "the plant sampled at h = {h} s: {e}; choose a shorter sample time",
                    h = Number::of(h)
                )));
            }
            let integrator = match t.get("integrator") {
                Some(i) if map_mask => {
                    return Err(i.err("the mask is a discrete map (mask.map): it has no integrator; remove this key"));
                }
                None if map_mask => Integrator::Map,
                Some(i) => {
                    let s = i.as_str()?;
                    Integrator::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
                        let names: Vec<String> = Integrator::ALL.iter().map(|m| format!("\"{}\"", m.name())).collect();
                        i.err(format!("expected one of {}, found \"{}\"", names.join(", "), shown(s, 40)))
                    })?
                }
                None => Integrator::Rk4,
            };
            if elementary && matches!(integrator, Integrator::Rk4 | Integrator::Heun) {
                let why = format!(
                    "the mask calls elementary functions (abs, tanh, ...), and its {} step has no exact expansion into Phi_h and phi_h; set integrator = \"euler\", or write the sensor's map itself with [mask] map",
                    integrator.name()
                );
                return Err(match t.get("integrator") {
                    Some(i) => i.err(why),
                    None => t.err("integrator", format!("{why} (the default integrator is rk4)")),
                });
            }
            let spectral_radius = match t.get("spectral_radius") {
                Some(i) => {
                    let rho = i.as_positive()?;
                    if rho > 1.0 {
                        return Err(i.err(format!(
                            "must be in (0, 1] (1: stability, below 1: a decay per sample), found {rho}",
                            rho = Number::of(rho)
                        )));
                    }
                    rho
                }
                None => 1.0,
            };
            t.finish(&["kind", "sample_time", "integrator", "spectral_radius"])?;
            Protocol::Digital(DigitalProtocol { sample_time: h, integrator, spectral_radius })
        }
        other => {
            let item = t.get("kind").expect("read above");
            return Err(item.err(format!("expected \"continuous\" or \"digital\", found \"{}\"", shown(other, 40))));
        }
    };
    Ok(out)
}
