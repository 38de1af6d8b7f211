fn main() {
    println!("hilltop {}", env!("CARGO_PKG_VERSION"));
}
