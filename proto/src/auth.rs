//! Bearer tokens: `authorization: Bearer <token>` on every call, compared in constant time. A farm has one
//! shared token and, optionally, per-worker tokens that are only valid with their own worker id.

use crate::Error;
use subtle::ConstantTimeEq;
use tonic::metadata::{Ascii, MetadataValue};

/// Who a token belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Identity {
    /// The shared token: any worker id.
    Shared,
    /// A per-worker token: only this worker id.
    Worker(String),
}

impl Identity {
    /// The one worker this identity may act as (none for the shared token).
    pub fn worker(&self) -> Option<&str> {
        match self {
            Identity::Shared => None,
            Identity::Worker(w) => Some(w),
        }
    }

    /// Check that a request naming `worker` may be made with this identity.
    pub fn allows(&self, worker: &str) -> Result<(), Error> {
        match self {
            Identity::Shared => Ok(()),
            Identity::Worker(w) if w == worker => Ok(()),
            Identity::Worker(w) => {
                Err(Error::PermissionDenied(format!("the token of worker `{w}` cannot act as worker `{worker}`")))
            }
        }
    }
}

/// The tokens a coordinator accepts.
#[derive(Clone, Default)]
pub struct TokenSet {
    shared: Option<Vec<u8>>,
    workers: Vec<(String, Vec<u8>)>,
}

impl std::fmt::Debug for TokenSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never print a token.
        f.debug_struct("TokenSet")
            .field("shared", &self.shared.is_some())
            .field("workers", &self.workers.len())
            .finish()
    }
}

/// A token must be printable ASCII (it travels in an HTTP header) and long enough not to be guessed.
pub fn check_token_text(token: &str) -> Result<(), String> {
    if token.len() < 16 {
        return Err(format!("token of {} characters is too short (at least 16)", token.len()));
    }
    if !token.bytes().all(|b| b.is_ascii_graphic()) {
        return Err("token has a character that is not printable ASCII".into());
    }
    Ok(())
}

impl TokenSet {
    pub fn new(shared: Option<String>) -> Result<Self, String> {
        if let Some(t) = &shared {
            check_token_text(t)?;
        }
        Ok(Self { shared: shared.map(String::into_bytes), workers: Vec::new() })
    }

    /// Parse per-worker tokens: one `<worker id> <token>` per line; `#` comments and blank lines skipped.
    pub fn add_worker_tokens(&mut self, text: &str) -> Result<(), String> {
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let (w, t) = line
                .split_once(char::is_whitespace)
                .ok_or_else(|| format!("line {}: expected `<worker id> <token>`", i + 1))?;
            gf_task::check_component(w).map_err(|e| format!("line {}: worker id: {e}", i + 1))?;
            let t = t.trim();
            check_token_text(t).map_err(|e| format!("line {}: {e}", i + 1))?;
            self.workers.push((w.to_owned(), t.as_bytes().to_vec()));
        }
        Ok(())
    }

    pub fn is_empty(&self) -> bool {
        self.shared.is_none() && self.workers.is_empty()
    }

    /// Check an `authorization` header value. Every configured token is compared (in constant time for
    /// tokens of equal length), so the time taken does not tell which one matched or how much of it.
    pub fn check(&self, header: Option<&str>) -> Result<Identity, Error> {
        let given = header.and_then(|h| h.strip_prefix("Bearer ")).ok_or(Error::Unauthenticated)?.as_bytes();
        let mut found: Option<Identity> = None;
        if let Some(s) = &self.shared {
            if bool::from(s.as_slice().ct_eq(given)) {
                found = Some(Identity::Shared);
            }
        }
        for (w, t) in &self.workers {
            if bool::from(t.as_slice().ct_eq(given)) && found.is_none() {
                found = Some(Identity::Worker(w.clone()));
            }
        }
        found.ok_or(Error::Unauthenticated)
    }

    /// A tonic server interceptor that refuses calls without a valid token and puts the caller's
    /// [`Identity`] into the request's extensions.
    pub fn interceptor(self) -> impl FnMut(tonic::Request<()>) -> Result<tonic::Request<()>, tonic::Status> + Clone {
        move |mut req: tonic::Request<()>| {
            let header = req.metadata().get("authorization").and_then(|v| v.to_str().ok());
            match self.check(header) {
                Ok(id) => {
                    req.extensions_mut().insert(id);
                    Ok(req)
                }
                Err(e) => Err(e.into()),
            }
        }
    }
}

/// The caller's identity, as the interceptor left it (calls that bypass it count as unauthenticated).
pub fn identity<T>(req: &tonic::Request<T>) -> Result<Identity, Error> {
    req.extensions().get::<Identity>().cloned().ok_or(Error::Unauthenticated)
}

/// A tonic client interceptor adding the bearer token to every call.
#[derive(Clone)]
pub struct BearerToken(Option<MetadataValue<Ascii>>);

impl std::fmt::Debug for BearerToken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BearerToken(..)")
    }
}

impl BearerToken {
    pub fn new(token: Option<&str>) -> Result<Self, String> {
        match token {
            None => Ok(Self(None)),
            Some(t) => {
                check_token_text(t)?;
                let v = format!("Bearer {t}").parse().map_err(|_| "token is not valid in an HTTP header".to_owned())?;
                Ok(Self(Some(v)))
            }
        }
    }
}

impl tonic::service::Interceptor for BearerToken {
    fn call(&mut self, mut req: tonic::Request<()>) -> Result<tonic::Request<()>, tonic::Status> {
        if let Some(v) = &self.0 {
            req.metadata_mut().insert("authorization", v.clone());
        }
        Ok(req)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_are_checked() {
        let mut t = TokenSet::new(Some("0123456789abcdef".into())).unwrap();
        t.add_worker_tokens("# comment\nw1 fedcba9876543210fedcba\n").unwrap();
        assert_eq!(t.check(Some("Bearer 0123456789abcdef")).unwrap(), Identity::Shared);
        assert_eq!(t.check(Some("Bearer fedcba9876543210fedcba")).unwrap(), Identity::Worker("w1".into()));
        assert_eq!(t.check(Some("Bearer 0123456789abcdeX")), Err(Error::Unauthenticated));
        assert_eq!(t.check(Some("0123456789abcdef")), Err(Error::Unauthenticated));
        assert_eq!(t.check(None), Err(Error::Unauthenticated));
        assert!(Identity::Worker("w1".into()).allows("w2").is_err());
        assert!(TokenSet::new(Some("short".into())).is_err());
    }
}
