fn main() {
    std::process::exit(lida_sensory_memory::run_process());
}
