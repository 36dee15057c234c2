//! A small blocking HTTP/1.1 client over one kept-alive connection (hyper's low-level client), for `bench
//! studio` and the tests: the path is sent exactly as written (`..` included), as an attacker would.

use axum::body::Bytes;
use http_body_util::{BodyExt, Full};
use hyper::client::conn::http1::SendRequest;
use hyper_util::rt::TokioIo;
use std::net::SocketAddr;

/// One answer.
#[derive(Debug, Clone)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// The body as JSON (Null when it is not JSON).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or(serde_json::Value::Null)
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(k, _)| k.eq_ignore_ascii_case(name)).map(|(_, v)| v.as_str())
    }
}

/// A client of one server.
#[derive(Debug)]
pub struct Client {
    rt: tokio::runtime::Runtime,
    addr: SocketAddr,
    conn: Option<SendRequest<Full<Bytes>>>,
}

impl Client {
    pub fn new(addr: SocketAddr) -> Result<Self, String> {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
        Ok(Self { rt, addr, conn: None })
    }

    pub fn get(&mut self, path: &str) -> Result<Reply, String> {
        self.request("GET", path, &[], b"")
    }

    pub fn post(&mut self, path: &str, body: &[u8]) -> Result<Reply, String> {
        self.request("POST", path, &[("content-type", "application/json")], body)
    }

    /// Send one request; `headers` may replace the Host (`127.0.0.1:<port>` otherwise).
    pub fn request(
        &mut self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: &[u8],
    ) -> Result<Reply, String> {
        let addr = self.addr;
        let reuse = self.conn.take().filter(|c| !c.is_closed());
        let body = Bytes::copy_from_slice(body);
        let (reply, conn) = self.rt.block_on(async move {
            let mut sender = match reuse {
                Some(s) => s,
                None => {
                    let stream =
                        tokio::net::TcpStream::connect(addr).await.map_err(|e| format!("connect {addr}: {e}"))?;
                    let (sender, conn) =
                        hyper::client::conn::http1::handshake(TokioIo::new(stream)).await.map_err(|e| e.to_string())?;
                    tokio::spawn(async move {
                        let _ = conn.await;
                    });
                    sender
                }
            };
            sender.ready().await.map_err(|e| e.to_string())?;
            let mut b = hyper::Request::builder().method(method).uri(path);
            if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
                b = b.header("host", addr.to_string());
            }
            for (k, v) in headers {
                b = b.header(*k, *v);
            }
            let req = b.body(Full::new(body)).map_err(|e| e.to_string())?;
            let resp = sender.send_request(req).await.map_err(|e| e.to_string())?;
            let status = resp.status().as_u16();
            let headers = resp
                .headers()
                .iter()
                .map(|(k, v)| (k.to_string(), String::from_utf8_lossy(v.as_bytes()).into_owned()))
                .collect();
            let body = resp.into_body().collect().await.map_err(|e| e.to_string())?.to_bytes().to_vec();
            Ok::<_, String>((Reply { status, headers, body }, sender))
        })?;
        self.conn = Some(conn);
        Ok(reply)
    }
}
