//! The examples' command line: `--help` prints the usage and exits 0; an argument an example
//! does not take is a one-line error and exit 2.

/// The arguments after the program's name, once none asks for help and each is one the
/// example takes: an option of `options` with its value, a switch of `switches`, or one of at
/// most `positional` plain values.
pub fn args(usage: &str, options: &[&str], switches: &[&str], positional: usize) -> Vec<String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--help" || a == "-h") {
        crate::out::say!("{usage}");
        std::process::exit(0);
    }
    let mut plain = 0;
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        if options.contains(&a.as_str()) {
            if rest.next().is_none() {
                fail(&format!("{a} needs a value"));
            }
        } else if !switches.contains(&a.as_str()) {
            if (a.starts_with('-') && a.parse::<f64>().is_err()) || plain == positional {
                fail(&format!("unknown argument {a:?}"));
            }
            plain += 1;
        }
    }
    args
}

/// Prints `message` as one line with a pointer to `--help` and exits 2.
pub fn fail(message: &str) -> ! {
    eprintln!("error: {message} (--help for the usage)");
    std::process::exit(2);
}
