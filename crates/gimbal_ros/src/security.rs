//! DDS Security the ROS 2 way: the `ROS_SECURITY_*` variables read as rcl
//! reads them, the node's enclave found in the keystore, and RustDDS's
//! builtin plugins (PKI-DH authentication, permissions access control,
//! AES-GCM-GMAC cryptography) loaded from it.
//!
//! - `ROS_SECURITY_ENABLE`: `true` turns security on; unset, empty or
//!   `false` leaves it off. rcl treats every other value as off; a node of
//!   ours refuses to start on one (`TRUE`, `1`, `yes`): a typo there would
//!   otherwise run the node unsecured without a word.
//! - `ROS_SECURITY_STRATEGY`: `Enforce`, or `Permissive` (also when unset
//!   or empty, as rcl). Other values are refused for the same reason.
//! - `ROS_SECURITY_KEYSTORE`: the keystore (`launch_scripts/keystore.sh` or
//!   `ros2 security create_keystore` makes one).
//! - `ROS_SECURITY_ENCLAVE_OVERRIDE`: the enclave to load instead of the
//!   node's own.
//!
//! The enclave is the override when set, else the node's `--ros-args
//! --enclave`, else the node's full name (`/<namespace>/<node>`). rcl's own
//! default is `/`, one enclave for a whole process of nodes; each of our
//! processes is one node, so its full name is the enclave a policy names it
//! by (`--enclave /` gives rcl's). Its folder is
//! `<keystore>/enclaves/<enclave>` with the six files of
//! [`ENCLAVE_FILES`].
//!
//! Without a usable enclave (no keystore, no folder, a file missing, or a
//! file RustDDS cannot load), `Enforce` refuses to start with an error
//! naming the path, and `Permissive` logs a warning naming it and runs
//! unsecured, as rcl does.

use std::path::{Path, PathBuf};

use crate::common::NodeError;

/// The files an enclave's folder must hold (rmw_dds_common's names).
pub const ENCLAVE_FILES: [&str; 6] =
    ["identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s", "permissions.p7s"];

/// `ROS_SECURITY_STRATEGY`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Strategy {
    /// Refuse to start without a usable enclave.
    Enforce,
    /// Warn and run unsecured without one (rcl's default).
    #[default]
    Permissive,
}

/// The `ROS_SECURITY_*` variables.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SecurityEnv {
    /// `ROS_SECURITY_ENABLE=true`.
    pub enabled: bool,
    /// `ROS_SECURITY_STRATEGY`.
    pub strategy: Strategy,
    /// `ROS_SECURITY_KEYSTORE` (unset or empty: none).
    pub keystore: Option<PathBuf>,
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE` (unset or empty: none).
    pub enclave_override: Option<String>,
}

/// Whether `s` is an enclave name: `/`, or `/` and segments of letters,
/// digits and `_`, as a ROS namespace.
fn enclave_ok(s: &str) -> bool {
    s == "/"
        || (s.starts_with('/')
            && s[1..]
                .split('/')
                .all(|seg| !seg.is_empty() && seg.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')))
}

/// How a node joins the domain, after the variables and the keystore.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Plan {
    /// Unsecured: security is off.
    Off,
    /// Unsecured although asked for (Permissive without a usable enclave):
    /// why, naming the path.
    Fallback(String),
    /// Secured with the enclave `name` from `dir`.
    Secured {
        /// The enclave's name, e.g. `/gimbal_controller`.
        name: String,
        /// Its folder in the keystore.
        dir: PathBuf,
    },
}

impl SecurityEnv {
    /// Reads the variables through `get`.
    ///
    /// # Errors
    /// [`NodeError::Env`] naming the variable and its value.
    pub fn from_lookup(get: &impl Fn(&str) -> Option<String>) -> Result<Self, NodeError> {
        let set = |k: &str| get(k).filter(|v| !v.is_empty());
        let enabled = match set("ROS_SECURITY_ENABLE").as_deref() {
            None | Some("false") => false,
            Some("true") => true,
            Some(v) => {
                return Err(NodeError::Env {
                    name: "ROS_SECURITY_ENABLE",
                    value: v.to_owned(),
                    reason: "must be true or false (rcl turns security on only for the exact value true)",
                });
            }
        };
        let strategy = match set("ROS_SECURITY_STRATEGY").as_deref() {
            None | Some("Permissive") => Strategy::Permissive,
            Some("Enforce") => Strategy::Enforce,
            Some(v) => {
                return Err(NodeError::Env {
                    name: "ROS_SECURITY_STRATEGY",
                    value: v.to_owned(),
                    reason: "must be Enforce or Permissive (spelt so; rcl reads any other value as Permissive)",
                });
            }
        };
        let enclave_override = set("ROS_SECURITY_ENCLAVE_OVERRIDE");
        if let Some(e) = &enclave_override
            && !enclave_ok(e)
        {
            return Err(NodeError::Env {
                name: "ROS_SECURITY_ENCLAVE_OVERRIDE",
                value: e.clone(),
                reason: "must be an absolute enclave name such as /gimbal_controller",
            });
        }
        Ok(Self { enabled, strategy, keystore: set("ROS_SECURITY_KEYSTORE").map(PathBuf::from), enclave_override })
    }

    /// The enclave to load: the override, else `default_enclave`.
    #[must_use]
    pub fn enclave<'a>(&'a self, default_enclave: &'a str) -> &'a str {
        self.enclave_override.as_deref().unwrap_or(default_enclave)
    }

    /// Decides how to join: off, secured from the enclave's folder, or (Permissive
    /// only) unsecured with the reason.
    ///
    /// # Errors
    /// [`NodeError::Security`] under `Enforce` without a usable enclave,
    /// naming the missing path.
    pub fn plan(&self, default_enclave: &str) -> Result<Plan, NodeError> {
        if !self.enabled {
            return Ok(Plan::Off);
        }
        let name = self.enclave(default_enclave).to_owned();
        match self.enclave_dir(&name) {
            Ok(dir) => Ok(Plan::Secured { name, dir }),
            Err(why) => self.without(why),
        }
    }

    /// Under `Enforce` the error, under `Permissive` the fallback.
    ///
    /// # Errors
    /// [`NodeError::Security`] under `Enforce`.
    pub fn without(&self, why: String) -> Result<Plan, NodeError> {
        match self.strategy {
            Strategy::Enforce => Err(NodeError::Security(format!(
                "{why} (ROS_SECURITY_STRATEGY=Enforce: the node does not start unsecured)"
            ))),
            Strategy::Permissive => Ok(Plan::Fallback(why)),
        }
    }

    /// The enclave's folder when it holds every file of [`ENCLAVE_FILES`].
    fn enclave_dir(&self, name: &str) -> Result<PathBuf, String> {
        if !enclave_ok(name) {
            return Err(format!("enclave {name:?} is not an absolute enclave name"));
        }
        let Some(keystore) = &self.keystore else {
            return Err("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set".into());
        };
        let dir = name
            .trim_start_matches('/')
            .split('/')
            .filter(|s| !s.is_empty())
            .fold(keystore.join("enclaves"), |d, s| d.join(s));
        if !dir.is_dir() {
            return Err(format!("enclave {name}: no folder {}", dir.display()));
        }
        if let Some(missing) = ENCLAVE_FILES.iter().map(|f| dir.join(f)).find(|p| !is_readable_file(p)) {
            return Err(format!("enclave {name}: missing or unreadable {}", missing.display()));
        }
        Ok(dir)
    }
}

fn is_readable_file(p: &Path) -> bool {
    std::fs::File::open(p).and_then(|f| f.metadata()).is_ok_and(|m| m.is_file())
}

/// What the process joined with, for the nodes' diagnostics: `off`,
/// `permissive fallback`, or the secured enclave's name.
static JOINED: std::sync::OnceLock<String> = std::sync::OnceLock::new();

/// Records how this process joined (the first call wins).
pub(crate) fn record(plan: &Plan) {
    let _ = JOINED.set(match plan {
        Plan::Off => "off".to_owned(),
        Plan::Fallback(_) => "off (permissive fallback)".to_owned(),
        Plan::Secured { name, .. } => format!("enclave {name}"),
    });
}

/// Whether this process joined a secured domain.
#[must_use]
pub fn secured() -> bool {
    joined().starts_with("enclave")
}

/// How this process joined the domain: `off`, `off (permissive fallback)` or
/// `enclave /name`; `off` before any context was made.
#[must_use]
pub fn joined() -> &'static str {
    JOINED.get().map_or("off", String::as_str)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> Result<SecurityEnv, NodeError> {
        let m: HashMap<String, String> = pairs.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect();
        SecurityEnv::from_lookup(&|k: &str| m.get(k).cloned())
    }

    fn keystore(enclave: &str, files: &[&str]) -> PathBuf {
        let root =
            std::env::temp_dir().join(format!("gimbal_sec_{}_{}", std::process::id(), enclave.replace('/', "_")));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("enclaves").join(enclave.trim_start_matches('/'));
        std::fs::create_dir_all(&dir).unwrap();
        for f in files {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        root
    }

    #[test]
    fn the_variables_are_read_as_rcl_reads_them_and_typos_are_refused() {
        assert_eq!(env(&[]).unwrap(), SecurityEnv::default());
        assert!(!env(&[("ROS_SECURITY_ENABLE", "false")]).unwrap().enabled);
        assert!(!env(&[("ROS_SECURITY_ENABLE", "")]).unwrap().enabled);
        let e = env(&[("ROS_SECURITY_ENABLE", "true"), ("ROS_SECURITY_STRATEGY", "Enforce")]).unwrap();
        assert!(e.enabled && e.strategy == Strategy::Enforce);
        assert_eq!(env(&[("ROS_SECURITY_STRATEGY", "")]).unwrap().strategy, Strategy::Permissive);
        for (k, v) in [
            ("ROS_SECURITY_ENABLE", "TRUE"),
            ("ROS_SECURITY_ENABLE", "1"),
            ("ROS_SECURITY_STRATEGY", "enforce"),
            ("ROS_SECURITY_ENCLAVE_OVERRIDE", "gimbal"),
            ("ROS_SECURITY_ENCLAVE_OVERRIDE", "/a//b"),
        ] {
            let msg = env(&[(k, v)]).unwrap_err().to_string();
            assert!(msg.contains(k) && msg.contains(v), "{msg}");
        }
        let e = env(&[("ROS_SECURITY_ENCLAVE_OVERRIDE", "/x/y"), ("ROS_SECURITY_KEYSTORE", "/ks")]).unwrap();
        assert_eq!((e.enclave("/gimbal_controller"), e.keystore.as_deref()), ("/x/y", Some(Path::new("/ks"))));
    }

    #[test]
    fn enforce_without_a_usable_enclave_names_what_is_missing_and_permissive_falls_back() {
        let full = keystore("/gimbal_controller", &ENCLAVE_FILES);
        let ks = full.display().to_string();
        let on = |strategy: &str, extra: &[(&str, &str)]| {
            let mut v = vec![("ROS_SECURITY_ENABLE", "true"), ("ROS_SECURITY_STRATEGY", strategy)];
            v.extend_from_slice(extra);
            env(&v).unwrap()
        };
        let plan = on("Enforce", &[("ROS_SECURITY_KEYSTORE", &ks)]).plan("/gimbal_controller").unwrap();
        assert_eq!(
            plan,
            Plan::Secured { name: "/gimbal_controller".into(), dir: full.join("enclaves").join("gimbal_controller") }
        );
        // No keystore variable.
        let msg = on("Enforce", &[]).plan("/gimbal_controller").unwrap_err().to_string();
        assert!(msg.contains("ROS_SECURITY_KEYSTORE") && msg.contains("Enforce"), "{msg}");
        // No folder for the enclave (here the override's).
        let e = on("Enforce", &[("ROS_SECURITY_KEYSTORE", &ks), ("ROS_SECURITY_ENCLAVE_OVERRIDE", "/other")]);
        let msg = e.plan("/gimbal_controller").unwrap_err().to_string();
        assert!(msg.contains(&format!("{ks}/enclaves/other")), "{msg}");
        // A missing file, named.
        let partial = keystore("/gimbal_sim", &ENCLAVE_FILES[..5]);
        let e = on("Enforce", &[("ROS_SECURITY_KEYSTORE", &partial.display().to_string())]);
        let msg = e.plan("/gimbal_sim").unwrap_err().to_string();
        assert!(msg.contains("gimbal_sim/permissions.p7s"), "{msg}");
        // Permissive: the same, as a fallback with the reason.
        let e = on("Permissive", &[("ROS_SECURITY_KEYSTORE", &partial.display().to_string())]);
        assert!(matches!(e.plan("/gimbal_sim").unwrap(), Plan::Fallback(why) if why.contains("permissions.p7s")));
        assert_eq!(env(&[]).unwrap().plan("/x").unwrap(), Plan::Off);
        let _ = std::fs::remove_dir_all(full);
        let _ = std::fs::remove_dir_all(partial);
    }
}
