//! A gRPC channel to the coordinator, with the bearer token, TLS (rustls) and message size limits.

use gf_proto::auth::BearerToken;
use gf_proto::pb::farm_client;
use std::path::PathBuf;
use std::time::Duration;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint};

/// The client type every farm caller uses.
pub type FarmClient = farm_client::FarmClient<InterceptedService<Channel, BearerToken>>;

/// How to reach the coordinator.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// `http://host:port`, or `https://host:port` for TLS.
    pub url: String,
    pub token: Option<String>,
    /// PEM file of the CA that signed the coordinator's certificate (https only; default: the system roots
    /// are not used, so this is required for https).
    pub tls_ca: Option<PathBuf>,
    /// Server name to check in the certificate (default: the URL's host).
    pub tls_domain: Option<String>,
}

/// A lazily connecting client: nothing is sent until the first call, and a lost connection is re-made on the
/// next call.
pub fn connect(opts: &ClientOptions) -> Result<FarmClient, String> {
    let mut ep = Endpoint::from_shared(opts.url.clone())
        .map_err(|e| format!("coordinator URL `{}`: {e}", opts.url))?
        .connect_timeout(Duration::from_secs(5))
        .tcp_nodelay(true)
        .http2_keep_alive_interval(Duration::from_secs(20))
        .keep_alive_timeout(Duration::from_secs(20))
        .keep_alive_while_idle(true);
    if opts.url.starts_with("https://") {
        let mut tls = ClientTlsConfig::new();
        match &opts.tls_ca {
            Some(p) => {
                let pem = std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()))?;
                tls = tls.ca_certificate(Certificate::from_pem(pem));
            }
            None => return Err("an https coordinator URL needs --tls-ca (the CA certificate, PEM)".into()),
        }
        if let Some(d) = &opts.tls_domain {
            tls = tls.domain_name(d.clone());
        }
        ep = ep.tls_config(tls).map_err(|e| format!("TLS: {e}"))?;
    } else if opts.tls_ca.is_some() {
        return Err("--tls-ca given but the coordinator URL is not https://".into());
    }
    let channel = ep.connect_lazy();
    let token = BearerToken::new(opts.token.as_deref())?;
    Ok(farm_client::FarmClient::with_interceptor(channel, token)
        .max_decoding_message_size(gf_proto::MAX_MESSAGE_BYTES)
        .max_encoding_message_size(gf_proto::MAX_MESSAGE_BYTES))
}
