//! Annual metrics on small constructed cases worked out by hand, including the IES
//! LM-83-12 rules (analysis period, sDA's shading rule, ASE's strict limits).

use std::f64::consts::PI;

use candela_daylight::metrics::*;

fn grid(sensors: usize, steps: usize, f: impl Fn(usize, usize) -> f32) -> HourlyIlluminance {
    let v = (0..sensors * steps)
        .map(|i| f(i / steps, i % steps))
        .collect();
    HourlyIlluminance::new(sensors, steps, v).unwrap()
}

/// Step times (middle of the hour) of a 365-day hourly year.
fn year() -> Vec<f64> {
    (0..8760).map(|i| (i % 24) as f64 + 0.5).collect()
}

#[test]
fn lm83_analysis_period_is_3650_hours() {
    let occ = Occupancy::lm83(year());
    assert_eq!(occ.occupied_hours(), 3650);
    // 8:30 (hour ending 9) is in, 7:30 and 18:30 are out, 17:30 is in.
    assert!(
        !occ.is_occupied(7) && occ.is_occupied(8) && occ.is_occupied(17) && !occ.is_occupied(18)
    );
    let custom = Occupancy::daily(year(), 9.0, 17.0).unwrap();
    assert_eq!(custom.occupied_hours(), 8 * 365);
    assert!(Occupancy::daily(year(), 17.0, 9.0).is_err());
    let idx = Occupancy::from_indices(10, &[1, 3, 3]).unwrap();
    assert_eq!(idx.occupied_hours(), 2);
    assert!(Occupancy::from_indices(10, &[10]).is_err());
}

/// Four sensors, eight steps at 7:30, 8:30, 9:30, 12:30, 15:30, 17:30, 18:30, 22:30: the
/// LM-83 schedule keeps steps 1..=5.
fn small() -> (HourlyIlluminance, Occupancy) {
    let rows: [[f32; 8]; 4] = [
        [500.0, 100.0, 300.0, 299.0, 1000.0, 2500.0, 900.0, 900.0],
        [0.0, 50.0, 60.0, 3000.0, 2000.0, 100.0, 0.0, 0.0],
        [400.0; 8],
        [0.0; 8],
    ];
    let e = grid(4, 8, |s, t| rows[s][t]);
    let occ = Occupancy::lm83([7.5, 8.5, 9.5, 12.5, 15.5, 17.5, 18.5, 22.5]);
    assert_eq!(occ.occupied_hours(), 5);
    (e, occ)
}

#[test]
fn daylight_autonomy_by_hand() {
    let (e, occ) = small();
    // Sensor 0, occupied values 100 300 299 1000 2500: three at >= 300 lx.
    // Sensor 1: 50 60 3000 2000 100: two. Sensor 2: all. Sensor 3: none.
    assert_eq!(
        daylight_autonomy(&e, &occ, 300.0).unwrap(),
        vec![0.6, 0.4, 1.0, 0.0]
    );
    assert_eq!(
        daylight_autonomy(&e, &occ, 1000.0).unwrap(),
        vec![0.4, 0.4, 0.0, 0.0]
    );
}

#[test]
fn udi_by_hand() {
    let (e, occ) = small();
    let u = useful_daylight_illuminance(&e, &occ, 100.0, 2000.0).unwrap();
    // Sensor 0: 100 (useful: the bounds are inclusive), 300, 299, 1000 useful, 2500 exceeded.
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(u[0].fell_short, 0.0) && close(u[0].useful, 0.8) && close(u[0].exceeded, 0.2));
    // Sensor 1: 50, 60 fell short; 2000, 100 useful; 3000 exceeded.
    assert!(close(u[1].fell_short, 0.4) && close(u[1].useful, 0.4) && close(u[1].exceeded, 0.2));
    assert!(close(u[2].useful, 1.0));
    assert!(close(u[3].fell_short, 1.0));
    assert!(useful_daylight_illuminance(&e, &occ, 2000.0, 100.0).is_err());
}

#[test]
fn sda_without_shading_by_hand() {
    let (e, occ) = small();
    let r = spatial_daylight_autonomy(&e, &occ, &SdaOptions::default()).unwrap();
    // At least 300 lx in at least 2.5 of the 5 hours: sensors 0 (3 h) and 2 (5 h).
    assert_eq!(r.hours_at_threshold, vec![3, 2, 5, 0]);
    assert_eq!(r.passing, vec![true, false, true, false]);
    assert_eq!(r.sda, 0.5);
    assert_eq!(r.occupied_hours, 5);
    assert!(r.blinds_closed.iter().all(|&c| !c));
}

#[test]
fn sda_lm83_shading_rule_by_hand() {
    // 100 points, 10 occupied hours. Shading open: points 0..60 get 500 lx, the others
    // 100 lx; closed: 200 lx, except point 99 (800 lx). Direct sun: hours 0..6 have 3
    // points above 1000 lx (3 % > 2 %: closed), hours 6..8 two points (2 %, not more than
    // 2 %: open), hours 8..10 three points at exactly 1000 lx (not above: open).
    let open = grid(100, 10, |s, _| if s < 60 { 500.0 } else { 100.0 });
    let closed = grid(100, 10, |s, _| if s == 99 { 800.0 } else { 200.0 });
    let direct = grid(100, 10, |s, t| match t {
        0..=5 if s < 3 => 1500.0,
        6 | 7 if s < 2 => 5000.0,
        8 | 9 if s < 3 => 1000.0,
        _ => 0.0,
    });
    let occ = Occupancy::always(10);
    let schedule = blinds_schedule(&direct, &occ, 1000.0, 0.02).unwrap();
    assert_eq!(
        schedule,
        vec![true, true, true, true, true, true, false, false, false, false]
    );
    let plain = spatial_daylight_autonomy(&open, &occ, &SdaOptions::default()).unwrap();
    assert_eq!(plain.sda, 0.6);
    let r = spatial_daylight_autonomy(
        &open,
        &occ,
        &SdaOptions {
            blinds: Blinds::lm83(&direct, &closed),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.blinds_closed, schedule);
    // Points 0..60: 300 lx or more only in the 4 open hours (4/10 < 50 %): fail. Point 99:
    // 800 lx in the 6 closed hours: pass. sDA = 1 %.
    assert_eq!(r.hours_at_threshold[0], 4);
    assert_eq!(r.hours_at_threshold[99], 6);
    assert_eq!(r.sda, 0.01);
    // An unoccupied hour never closes the shading.
    let occ2 = Occupancy::from_flags((0..10).map(|i| i >= 3).collect());
    let s2 = blinds_schedule(&direct, &occ2, 1000.0, 0.02).unwrap();
    assert_eq!(s2[..3], [false, false, false]);
    // Mismatched sizes are errors.
    let small_direct = grid(10, 10, |_, _| 0.0);
    assert!(spatial_daylight_autonomy(
        &open,
        &occ,
        &SdaOptions {
            blinds: Blinds::lm83(&small_direct, &closed),
            ..Default::default()
        }
    )
    .is_err());
}

#[test]
fn ase_lm83_by_hand() {
    // A full year, LM-83 schedule (3650 h). Direct sun on point 0: 1500 lx in 251 occupied
    // hours (exposed: more than 250); point 1: 1500 lx in exactly 250 (not exposed);
    // point 2: exactly 1000 lx all day (not more than 1000 lx: not exposed); point 3:
    // 1500 lx at 7:30 every day (unoccupied: not exposed).
    let hours = year();
    let occ = Occupancy::lm83(hours.iter().copied());
    let occupied: Vec<usize> = (0..8760).filter(|&t| occ.is_occupied(t)).collect();
    let first_251: std::collections::HashSet<usize> = occupied[..251].iter().copied().collect();
    let direct = grid(4, 8760, |s, t| match s {
        0 if first_251.contains(&t) => 1500.0,
        1 if first_251.contains(&t) && t != occupied[250] => 1500.0,
        2 => 1000.0,
        3 if (hours[t] - 7.5).abs() < 1e-9 => 1500.0,
        _ => 0.0,
    });
    let a = annual_sunlight_exposure(&direct, &occ, 1000.0, 250).unwrap();
    assert_eq!(a.hours_above, vec![251, 250, 0, 0]);
    assert_eq!(a.exposed, vec![true, false, false, false]);
    assert_eq!(a.ase, 0.25);
}

#[test]
fn daylight_factor_and_overcast_sky() {
    assert!((daylight_factor(250.0, 10_000.0).unwrap() - 2.5).abs() < 1e-12);
    assert!(daylight_factor(1.0, 0.0).is_err());
    assert!(daylight_factor(f64::NAN, 1.0).is_err());
    // ∫ Lz (1 + 2 cos θ)/3 cos θ dΩ by the midpoint rule in cos θ.
    let n = 100_000;
    let num: f64 = (0..n)
        .map(|i| {
            let mu = (i as f64 + 0.5) / n as f64;
            (1.0 + 2.0 * mu) / 3.0 * mu
        })
        .sum::<f64>()
        * 2.0
        * PI
        / n as f64;
    assert!((cie_overcast_horizontal_illuminance(1.0) / num - 1.0).abs() < 1e-8);
}

#[test]
fn bad_inputs_are_errors() {
    assert!(HourlyIlluminance::new(2, 2, vec![1.0, f32::NAN, 0.0, 0.0]).is_err());
    assert!(HourlyIlluminance::new(2, 2, vec![1.0; 3]).is_err());
    let e = grid(2, 3, |_, _| 1.0);
    assert!(matches!(
        daylight_autonomy(&e, &Occupancy::always(4), 300.0),
        Err(MetricsError::Steps { .. })
    ));
    assert!(matches!(
        daylight_autonomy(&e, &Occupancy::from_flags(vec![false; 3]), 300.0),
        Err(MetricsError::NoOccupiedHours)
    ));
    assert!(daylight_autonomy(&e, &Occupancy::always(3), f64::NAN).is_err());
    assert!(spatial_daylight_autonomy(
        &e,
        &Occupancy::always(3),
        &SdaOptions {
            time_fraction: 1.5,
            ..Default::default()
        }
    )
    .is_err());
    let empty = HourlyIlluminance::new(0, 3, vec![]).unwrap();
    assert!(matches!(
        annual_sunlight_exposure(&empty, &Occupancy::always(3), 1000.0, 250),
        Err(MetricsError::NoSensors)
    ));
}
