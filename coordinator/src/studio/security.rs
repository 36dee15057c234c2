//! The studio's guards: who may connect (loopback, or a token compared in constant time), which Host a
//! page may be served under (no DNS rebinding onto a loopback server), and which files may be read (only
//! inside a given folder: no `..`, no absolute paths, no symlink leading out).

use super::{ApiError, Studio};
use crate::CommandError;
use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::net::SocketAddr;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;
use subtle::ConstantTimeEq;

/// The cookie that carries the token after the first `?token=` visit.
pub const TOKEN_COOKIE: &str = "garmentfarm_studio_token";

/// Loopback needs nothing; any other address needs a token.
pub fn check_listen(addr: SocketAddr, token: Option<&str>) -> Result<(), CommandError> {
    if let Some(t) = token {
        if t.len() < 8 {
            return Err(CommandError::input("--token: use at least 8 characters"));
        }
        // It travels in a URL (`?token=`) and a cookie as written: only characters both keep as they are.
        if let Some(c) = t.chars().find(|c| !(c.is_ascii_alphanumeric() || "-._~".contains(*c))) {
            return Err(CommandError::input(format!("--token: `{c}` is not allowed (use letters, digits, - . _ ~)")));
        }
    }
    if !addr.ip().is_loopback() && token.is_none() {
        return Err(CommandError::input(format!(
            "--listen {addr}: serving beyond loopback needs --token (every request must then carry it)"
        )));
    }
    Ok(())
}

fn token_eq(given: &str, want: &str) -> bool {
    // ct_eq on slices of different lengths returns false without comparing: the length is not secret.
    bool::from(given.as_bytes().ct_eq(want.as_bytes()))
}

fn cookie_token(headers: &HeaderMap) -> Option<&str> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|c| c.trim().split_once('='))
        .find(|(k, _)| *k == TOKEN_COOKIE)
        .map(|(_, v)| v)
}

fn query_token(query: Option<&str>) -> Option<&str> {
    query?.split('&').filter_map(|kv| kv.split_once('=')).find(|(k, _)| *k == "token").map(|(_, v)| v)
}

fn bearer(headers: &HeaderMap) -> Option<&str> {
    headers.get(header::AUTHORIZATION)?.to_str().ok()?.strip_prefix("Bearer ")
}

/// Without a token the server answers only to loopback Host names (`127.0.0.1:port`, `localhost:port`,
/// `[::1]:port`): a page from elsewhere that rebinds its DNS name to 127.0.0.1 sends its own Host.
fn loopback_host(headers: &HeaderMap, port: u16) -> bool {
    let Some(host) = headers.get(header::HOST).and_then(|h| h.to_str().ok()) else { return false };
    let p = port.to_string();
    ["127.0.0.1", "localhost", "[::1]"]
        .iter()
        .any(|h| host.strip_prefix(h).and_then(|r| r.strip_prefix(':')) == Some(&p))
}

/// Every request passes here first.
pub async fn guard(State(st): State<Arc<Studio>>, req: Request, next: Next) -> Response {
    let Some(want) = st.token.as_deref() else {
        if !loopback_host(req.headers(), st.port) {
            return ApiError(
                StatusCode::FORBIDDEN,
                "unexpected Host: the studio answers to loopback names only".into(),
            )
            .into_response();
        }
        return next.run(req).await;
    };
    let from_query = query_token(req.uri().query()).filter(|t| token_eq(t, want)).is_some();
    let ok = from_query
        || bearer(req.headers()).is_some_and(|t| token_eq(t, want))
        || cookie_token(req.headers()).is_some_and(|t| token_eq(t, want));
    if !ok {
        return ApiError(StatusCode::UNAUTHORIZED, "a valid token is needed (open the URL with ?token=...)".into())
            .into_response();
    }
    let mut resp = next.run(req).await;
    if from_query {
        let cookie = format!("{TOKEN_COOKIE}={want}; HttpOnly; SameSite=Strict; Path=/");
        if let Ok(v) = header::HeaderValue::from_str(&cookie) {
            resp.headers_mut().insert(header::SET_COOKIE, v);
        }
    }
    resp
}

/// `rel` (a path from a URL, `/`-separated) inside `root`, or an error: only plain names are allowed (no
/// `..`, `.`, absolute paths, backslashes or NULs), and the real path, symlinks resolved, must stay inside
/// the real `root`. The file must exist.
pub fn resolve_inside(root: &Path, rel: &str) -> Result<PathBuf, ApiError> {
    let refuse = || ApiError(StatusCode::FORBIDDEN, format!("`{rel}`: not a path inside the served folder"));
    if rel.is_empty() || rel.contains('\\') || rel.contains('\0') {
        return Err(refuse());
    }
    let p = Path::new(rel);
    if !p.components().all(|c| matches!(c, Component::Normal(_)))
        || rel.split('/').any(|s| s.is_empty() || s == "." || s == "..")
    {
        return Err(refuse());
    }
    let real_root = root.canonicalize().map_err(|e| ApiError::not_found(format!("{}: {e}", root.display())))?;
    let real = real_root.join(p).canonicalize().map_err(|_| ApiError::not_found(format!("`{rel}`: no such file")))?;
    if !real.starts_with(&real_root) {
        return Err(refuse());
    }
    Ok(real)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listen_rules() {
        assert!(check_listen("127.0.0.1:0".parse().unwrap(), None).is_ok());
        assert!(check_listen("[::1]:0".parse().unwrap(), None).is_ok());
        let e = check_listen("0.0.0.0:8731".parse().unwrap(), None).unwrap_err().to_string();
        assert!(e.contains("needs --token"), "{e}");
        assert!(check_listen("0.0.0.0:8731".parse().unwrap(), Some("0123456789")).is_ok());
        assert!(check_listen("0.0.0.0:8731".parse().unwrap(), Some("short")).is_err());
        let e = check_listen("0.0.0.0:8731".parse().unwrap(), Some("0123456789;x")).unwrap_err().to_string();
        assert!(e.contains("`;` is not allowed"), "{e}");
    }

    #[test]
    fn token_comparison() {
        assert!(token_eq("0123456789", "0123456789"));
        assert!(!token_eq("0123456788", "0123456789"));
        assert!(!token_eq("012345678", "0123456789"));
        assert!(!token_eq("", "0123456789"));
    }

    #[test]
    fn paths_stay_inside() {
        let d = tempfile::tempdir().unwrap();
        let root = d.path().join("root");
        std::fs::create_dir_all(root.join("a")).unwrap();
        std::fs::write(root.join("a/f.txt"), "x").unwrap();
        std::fs::write(d.path().join("secret.txt"), "s").unwrap();
        assert!(resolve_inside(&root, "a/f.txt").is_ok());
        for bad in ["../secret.txt", "a/../../secret.txt", "/etc/passwd", "a//f.txt", "./a/f.txt", "a\\f.txt", ""] {
            assert_eq!(resolve_inside(&root, bad).unwrap_err().0, StatusCode::FORBIDDEN, "{bad}");
        }
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(d.path().join("secret.txt"), root.join("a/link.txt")).unwrap();
            assert_eq!(resolve_inside(&root, "a/link.txt").unwrap_err().0, StatusCode::FORBIDDEN);
        }
        assert_eq!(resolve_inside(&root, "a/missing.txt").unwrap_err().0, StatusCode::NOT_FOUND);
    }
}
