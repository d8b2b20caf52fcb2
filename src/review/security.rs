//! The review server's guard: every request must carry the session's random token, name
//! this server as its `Host` and, when the browser sends one, come from this server's
//! `Origin`. The token keeps other local users and web pages from reading or editing the
//! landmark files; the Host check defeats DNS rebinding (a foreign name resolving to
//! 127.0.0.1), and the Origin check refuses cross-site form posts and fetches even if a
//! token leaked into another page. Files are never looked up by a path from the request:
//! routes name a view or a render, and the server maps that name to a file it chose, so a
//! `../` in a URL can only ever miss a route.

use crate::error::{Error, Result};

/// Bytes of randomness in a token: 256 bits, far beyond guessing over a local socket.
pub const TOKEN_BYTES: usize = 32;

/// The request header a page's scripts send the token in (images use `?token=`).
pub const TOKEN_HEADER: &str = "X-Facefit-Token";

/// A session token: hex of [`TOKEN_BYTES`] bytes from the operating system's CSPRNG.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl std::fmt::Debug for Token {
    // A token is a credential: keep it out of debug logs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(..)")
    }
}

impl Token {
    /// A fresh random token.
    ///
    /// # Errors
    /// [`Error::Setting`] when the operating system's random source is unavailable.
    pub fn generate() -> Result<Token> {
        let mut bytes = [0u8; TOKEN_BYTES];
        getrandom::fill(&mut bytes)
            .map_err(|e| Error::Setting(format!("no random source for the review token: {e}")))?;
        Ok(Token(bytes.iter().map(|b| format!("{b:02x}")).collect()))
    }

    /// A fixed token, for tests that need a known URL.
    ///
    /// # Errors
    /// [`Error::Setting`] unless `text` is 16 to 128 ASCII letters or digits (URL-safe, and
    /// long enough not to be guessed).
    pub fn from_text(text: &str) -> Result<Token> {
        let ok = (MIN_TOKEN_CHARS..=MAX_TOKEN_CHARS).contains(&text.len())
            && text.bytes().all(|b| b.is_ascii_alphanumeric());
        if !ok {
            return Err(Error::Setting(format!(
                "review token must be {MIN_TOKEN_CHARS} to {MAX_TOKEN_CHARS} letters or digits"
            )));
        }
        Ok(Token(text.to_owned()))
    }

    /// The token's text, as it appears in the URL.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `given` is this token, compared in constant time so the response time says
    /// nothing about how many leading characters were right.
    pub fn matches(&self, given: &str) -> bool {
        let (a, b) = (self.0.as_bytes(), given.as_bytes());
        if a.len() != b.len() {
            return false;
        }
        a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
    }
}

/// Shortest fixed token accepted: 16 characters.
const MIN_TOKEN_CHARS: usize = 16;
/// Longest fixed token accepted.
const MAX_TOKEN_CHARS: usize = 128;

/// Why a request was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// No token or a wrong one: 403.
    Token,
    /// A `Host` header that is not this server: 403.
    Host(String),
    /// An `Origin` header that is not this server: 403.
    Origin(String),
}

impl Refusal {
    /// The one-line message sent back and logged.
    pub fn message(&self) -> String {
        match self {
            Refusal::Token => "missing or wrong token: open the URL facefit review printed".into(),
            Refusal::Host(h) => format!("foreign Host '{h}' refused: this server is local only"),
            Refusal::Origin(o) => {
                format!("foreign Origin '{o}' refused: this server is local only")
            }
        }
    }
}

/// What the guard needs of a request.
#[derive(Clone, Debug, Default)]
pub struct RequestFacts<'a> {
    /// The `Host` header, if any.
    pub host: Option<&'a str>,
    /// The `Origin` header, if any.
    pub origin: Option<&'a str>,
    /// The token header, if any.
    pub token_header: Option<&'a str>,
    /// The `token` query parameter, if any.
    pub token_query: Option<&'a str>,
}

/// Host names that mean this machine's loopback; `localhost` too, since browsers may be
/// pointed at it by hand.
const LOCAL_NAMES: [&str; 2] = ["127.0.0.1", "localhost"];

/// Whether `host` (a `Host` header, `name:port`) names this server on `port`.
pub fn is_own_host(host: &str, port: u16) -> bool {
    match host.rsplit_once(':') {
        Some((name, p)) => {
            LOCAL_NAMES.iter().any(|n| n.eq_ignore_ascii_case(name)) && p == port.to_string()
        }
        None => false,
    }
}

/// Whether `origin` (an `Origin` header, `scheme://host:port`) is this server's page.
pub fn is_own_origin(origin: &str, port: u16) -> bool {
    origin
        .strip_prefix("http://")
        .is_some_and(|host| is_own_host(host, port))
}

/// Checks one request: Host first (a rebinding page must learn nothing, not even that a
/// token is wanted), then Origin, then the token from the header or the query.
///
/// # Errors
/// The [`Refusal`] to answer with 403.
pub fn check(facts: &RequestFacts<'_>, port: u16, token: &Token) -> Result<(), Refusal> {
    let host = facts.host.unwrap_or("");
    if !is_own_host(host, port) {
        return Err(Refusal::Host(host.to_owned()));
    }
    if let Some(origin) = facts.origin {
        if !is_own_origin(origin, port) {
            return Err(Refusal::Origin(origin.to_owned()));
        }
    }
    let given = facts.token_header.or(facts.token_query).unwrap_or("");
    if !token.matches(given) {
        return Err(Refusal::Token);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn token() -> Token {
        Token::from_text("abcdefghijklmnop0123").unwrap()
    }

    fn facts<'a>(host: &'a str, origin: Option<&'a str>, t: Option<&'a str>) -> RequestFacts<'a> {
        RequestFacts {
            host: Some(host),
            origin,
            token_header: None,
            token_query: t,
        }
    }

    #[test]
    fn generated_tokens_are_long_hex_and_differ() {
        let a = Token::generate().unwrap();
        let b = Token::generate().unwrap();
        assert_eq!(a.as_str().len(), 2 * TOKEN_BYTES);
        assert!(a.as_str().bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }

    #[test]
    fn the_right_token_from_the_own_host_passes() {
        let t = token();
        let f = facts("127.0.0.1:8123", None, Some(t.as_str()));
        assert_eq!(check(&f, 8123, &t), Ok(()));
        let f = facts(
            "localhost:8123",
            Some("http://localhost:8123"),
            Some(t.as_str()),
        );
        assert_eq!(check(&f, 8123, &t), Ok(()));
    }

    #[test]
    fn a_wrong_or_missing_token_is_refused() {
        let t = token();
        assert_eq!(
            check(
                &facts("127.0.0.1:1", None, Some("abcdefghijklmnop0124")),
                1,
                &t
            ),
            Err(Refusal::Token)
        );
        assert_eq!(
            check(&facts("127.0.0.1:1", None, None), 1, &t),
            Err(Refusal::Token)
        );
        assert!(!t.matches("abc"));
    }

    #[test]
    fn a_foreign_host_or_another_port_is_refused_before_the_token_is_looked_at() {
        let t = token();
        let f = facts("evil.example:8123", None, Some(t.as_str()));
        assert!(matches!(check(&f, 8123, &t), Err(Refusal::Host(_))));
        let f = facts("127.0.0.1:9999", None, Some(t.as_str()));
        assert!(matches!(check(&f, 8123, &t), Err(Refusal::Host(_))));
        let f = RequestFacts::default();
        assert!(matches!(check(&f, 8123, &t), Err(Refusal::Host(_))));
    }

    #[test]
    fn a_foreign_origin_is_refused_even_with_the_token() {
        let t = token();
        for origin in ["http://evil.example", "https://127.0.0.1:8123", "null"] {
            let f = facts("127.0.0.1:8123", Some(origin), Some(t.as_str()));
            assert!(
                matches!(check(&f, 8123, &t), Err(Refusal::Origin(_))),
                "{origin}"
            );
        }
    }

    #[test]
    fn fixed_tokens_must_be_long_and_url_safe() {
        assert!(Token::from_text("short").is_err());
        assert!(Token::from_text("abcdefghijklmnop/../").is_err());
        assert!(Token::from_text("abcdefghijklmnopqrst").is_ok());
    }
}
