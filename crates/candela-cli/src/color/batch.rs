//! The JSON request protocol of `candela color batch`: one request object per line with
//! an `op` field; the answer is `{"ok": result}` or `{"error": message}`.

use anyhow::{anyhow, bail, Context, Result};
use candela_color::{
    cct, chromaticity as ch, illuminant, photometry, Cat, DeltaE, Grid, MgfColor, Observer,
    RgbSpace, Spectrum,
};
use serde_json::{json, Value};

fn field<'a>(req: &'a Value, name: &str) -> Result<&'a Value> {
    req.get(name)
        .ok_or_else(|| anyhow!("missing field '{name}'"))
}

fn num(req: &Value, name: &str) -> Result<f64> {
    let v = field(req, name)?
        .as_f64()
        .ok_or_else(|| anyhow!("field '{name}' must be a number"))?;
    if !v.is_finite() {
        bail!("field '{name}' must be finite");
    }
    Ok(v)
}

fn text<'a>(req: &'a Value, name: &str) -> Result<&'a str> {
    field(req, name)?
        .as_str()
        .ok_or_else(|| anyhow!("field '{name}' must be a string"))
}

fn vector(req: &Value, name: &str) -> Result<Vec<f64>> {
    let arr = field(req, name)?
        .as_array()
        .ok_or_else(|| anyhow!("field '{name}' must be an array"))?;
    arr.iter()
        .map(|v| {
            v.as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| anyhow!("'{name}' holds a non-number"))
        })
        .collect()
}

fn triple(req: &Value, name: &str) -> Result<[f64; 3]> {
    let v = vector(req, name)?;
    v.try_into()
        .map_err(|v: Vec<f64>| anyhow!("'{name}' needs 3 values, got {}", v.len()))
}

fn pair(req: &Value, name: &str) -> Result<[f64; 2]> {
    let v = vector(req, name)?;
    v.try_into()
        .map_err(|v: Vec<f64>| anyhow!("'{name}' needs 2 values, got {}", v.len()))
}

fn spectrum(req: &Value, name: &str) -> Result<Spectrum> {
    let s = field(req, name)?;
    Ok(Spectrum::new(
        vector(s, "wavelengths")?,
        vector(s, "values")?,
    )?)
}

fn observer(req: &Value) -> Result<Observer> {
    match req.get("observer") {
        None => Ok(Observer::Cie1931TwoDegree),
        Some(v) => Ok(Observer::from_name(
            &v.as_str()
                .map(str::to_string)
                .unwrap_or_else(|| v.to_string()),
        )?),
    }
}

fn space(req: &Value, name: &str) -> Result<RgbSpace> {
    Ok(RgbSpace::by_name(text(req, name)?)?)
}

fn matrix_json(m: candela_color::Mat3) -> Value {
    json!(m.0)
}

/// Answer one request.
pub fn answer(req: &Value) -> Result<Value> {
    let op = text(req, "op")?;
    let r = req;
    let result: Result<Value> = (|| {
        Ok(match op {
            "spectrum_xyz" => json!(observer(r)?.cmfs().xyz_of(&spectrum(r, "spectrum")?)?),
            "reflective_xyz" => json!(observer(r)?
                .cmfs()
                .xyz_reflective(&spectrum(r, "reflectance")?, &spectrum(r, "illuminant")?)?),
            "resample" => {
                let s = spectrum(r, "spectrum")?;
                let g = Grid::new(num(r, "start")?, num(r, "end")?, num(r, "step")?)?;
                json!(s.sample(&g, super::extrapolation(text(r, "extrapolation")?)?))
            }
            "illuminant" => {
                let s = illuminant::by_name(text(r, "name")?)?;
                json!({"wavelengths": s.wavelengths(), "values": s.values()})
            }
            "d_series" => {
                let s = illuminant::d_series(num(r, "cct")?)?;
                json!({"wavelengths": s.wavelengths(), "values": s.values()})
            }
            "daylight_xy" => json!(illuminant::daylight_xy(num(r, "cct")?)?),
            "blackbody" => {
                let g = Grid::new(num(r, "start")?, num(r, "end")?, num(r, "step")?)?;
                json!(illuminant::blackbody(num(r, "temperature")?, &g)?.values())
            }
            "xyz_to_xy" => json!(ch::xyz_to_xy(triple(r, "xyz")?)),
            "xyz_to_xyy" => json!(ch::xyz_to_xyy(triple(r, "xyz")?)),
            "xyy_to_xyz" => json!(ch::xyy_to_xyz(triple(r, "xyy")?)),
            "xy_to_uv_prime" => json!(ch::xy_to_uv_prime(pair(r, "xy")?)),
            "xyz_to_uv_prime" => json!(ch::xyz_to_uv_prime(triple(r, "xyz")?)),
            "xy_to_uv1960" => json!(ch::xy_to_uv1960(pair(r, "xy")?)),
            "xyz_to_lab" => json!(ch::xyz_to_lab(triple(r, "xyz")?, triple(r, "white")?)),
            "lab_to_xyz" => json!(ch::lab_to_xyz(triple(r, "lab")?, triple(r, "white")?)),
            "xyz_to_luv" => json!(ch::xyz_to_luv(triple(r, "xyz")?, triple(r, "white")?)),
            "luv_to_xyz" => json!(ch::luv_to_xyz(triple(r, "luv")?, triple(r, "white")?)),
            "lab_to_lch" => json!(ch::to_lch(triple(r, "lab")?)),
            "cct" => {
                let (t, duv) = cct::cct_robertson(pair(r, "xy")?)?;
                json!([t, duv])
            }
            "rgb_to_xyz_matrix" => matrix_json(space(r, "space")?.to_xyz_matrix()),
            "rgb_to_xyz" => json!(space(r, "space")?.to_xyz(triple(r, "rgb")?)),
            "xyz_to_rgb" => json!(space(r, "space")?.from_xyz(triple(r, "xyz")?)),
            "rgb_to_rgb" => {
                let from = space(r, "from")?;
                let to = space(r, "to")?;
                let cat = match r.get("cat") {
                    None | Some(Value::Null) => None,
                    Some(Value::String(c)) if c == "none" => None,
                    Some(Value::String(c)) => Some(Cat::from_name(c)?),
                    Some(other) => bail!("field 'cat' must be a string, got {other}"),
                };
                json!(from.conversion_to(&to, cat)?.apply(triple(r, "rgb")?))
            }
            "adapt" => {
                let cat = Cat::from_name(text(r, "cat")?)?;
                json!(cat.adapt(triple(r, "xyz")?, triple(r, "from")?, triple(r, "to")?)?)
            }
            "delta_e" => {
                let f = DeltaE::from_name(text(r, "formula")?)?;
                json!(f.between(triple(r, "lab1")?, triple(r, "lab2")?))
            }
            "encode" | "decode" => {
                let t = super::transfer(text(r, "transfer")?)?;
                let v = vector(r, "values")?;
                let out: Vec<f64> = if op == "encode" {
                    v.iter().map(|&x| t.encode(x)).collect()
                } else {
                    v.iter().map(|&x| t.decode(x)).collect()
                };
                json!(out)
            }
            "luminous" => json!(photometry::luminous(&spectrum(r, "spectrum")?)),
            "scotopic_luminous" => json!(photometry::scotopic_luminous(&spectrum(r, "spectrum")?)),
            "mgf_cxy" => {
                let c = MgfColor::from_cxy(num(r, "x")?, num(r, "y")?)?;
                json!({"xy": c.xy(), "samples": c.samples().to_vec()})
            }
            "mgf_cspec" => {
                let c =
                    MgfColor::from_cspec(num(r, "min")?, num(r, "max")?, &vector(r, "values")?)?;
                json!({"xy": c.xy(), "samples": c.samples().to_vec(), "efficacy": c.efficacy()})
            }
            "mgf_cct" => {
                let c = MgfColor::from_cct(num(r, "temperature")?)?;
                json!({"xy": c.xy(), "samples": c.samples().to_vec()})
            }
            other => bail!("unknown op '{other}'"),
        })
    })();
    let value = result.with_context(|| format!("op '{op}'"))?;
    if contains_null(&value) {
        bail!("op '{op}': the result is not finite (NaN or infinity) for these inputs");
    }
    Ok(value)
}

/// serde_json turns NaN and infinities into null; no answer legitimately holds null.
fn contains_null(v: &Value) -> bool {
    match v {
        Value::Null => true,
        Value::Array(a) => a.iter().any(contains_null),
        Value::Object(o) => o.values().any(contains_null),
        _ => false,
    }
}
