fn main() {
    let name = std::env::args().nth(1).unwrap();
    let ex = viscera::experiments::run(&name).unwrap();
    for s in &ex.series {
        println!("{:?}", s.params);
        let cols = &s.columns;
        let n = cols[0].1.len();
        let stride = std::env::var("STRIDE").ok().and_then(|s| s.parse().ok()).unwrap_or((n / 25).max(1));
        for i in (0..n).step_by(stride) {
            println!("  {}", cols.iter().map(|(_, c)| format!("{:10.5}", c[i])).collect::<Vec<_>>().join(" "));
        }
    }
    for c in &ex.checks { println!("{} {}: {}", if c.passed {"PASS"} else {"FAIL"}, c.name, c.detail); }
    for (k, v) in &ex.summary { println!("{k} = {v}"); }
}
