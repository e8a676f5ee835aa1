fn main() {
    let path = std::env::args().nth(1).unwrap();
    let threads: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(0);
    let cfg = silo::config::Config::from_file(std::path::Path::new(&path)).unwrap();
    silo::threads::with_threads(threads, || {
    let (sim, st) = silo::pack::pack(&cfg, |_t, _m, _x| {}).unwrap();
    println!("{st:?} rebuilds={} pairs={}", sim.rebuilds, sim.lists.pairs.len());
    });
}
