//! Recirculation: the schedule's count of removals, a constant particle
//! count, the same ids put back without overlap, and pass counts.

mod common;

fn bed(rate: f64) -> silo::step::Simulation {
    let extra = format!("discharge: {{rate_per_min: {rate}}}\nseed: 9\n");
    let cfg = common::silo_config(common::SMALL_SILO, 400, &extra);
    let (mut sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    sim.enable_discharge(&cfg, None).unwrap();
    sim
}

#[test]
fn removals_follow_the_schedule_and_nothing_is_lost() {
    for rate in [600.0, 6000.0] {
        let mut sim = bed(rate);
        let n = sim.particles.len();
        let r = sim.kind().radius;
        let steps = 50_000; // 0.5 s
        let mut inserted_checked = 0;
        for _ in 0..steps {
            sim.advance(1).unwrap();
            if sim.last_events().inserted > 0 {
                // The particle just put back (placed after this step's drift,
                // so still exactly at the insertion height) overlaps nothing.
                let p = &sim.particles;
                for (k, x) in p.pos.iter().enumerate() {
                    if x.z == 0.3 - r {
                        for (j, y) in p.pos.iter().enumerate() {
                            assert!(
                                j == k || (x - y).norm() >= 2.0 * r,
                                "reinserted particle overlaps"
                            );
                        }
                        inserted_checked += 1;
                    }
                }
            }
        }
        let (d, _) = sim.recirculation.as_ref().unwrap();
        let due = (0.5 * rate / 60.0).round() as u64;
        println!(
            "rate {rate}: removed {} (schedule {due}), inserted {}, queued {}",
            d.removed,
            d.inserted,
            d.queue.len()
        );
        // Exactly the schedule's count (a full orifice never makes a removal wait).
        assert_eq!(d.removed, due);
        assert_eq!(d.inserted + d.queue.len() as u64, d.removed);
        assert!(inserted_checked > 0);
        let p = &sim.particles;
        assert_eq!(p.len(), n);
        let mut ids = p.id.clone();
        ids.sort_unstable();
        assert_eq!(
            ids,
            (0..n as u32).collect::<Vec<_>>(),
            "ids must stay a permutation"
        );
        assert_eq!(p.passes.iter().map(|&x| x as u64).sum::<u64>(), d.removed);
    }
}
