//! Errors: [`WebError`] for starting the server, [`ApiError`] for a request (its status
//! says whose fault it is).

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use std::net::SocketAddr;
use thiserror::Error;

/// Why the server could not start or stopped.
#[derive(Debug, Error)]
pub enum WebError {
    /// The listening socket could not be bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The first volume could not be opened.
    #[error("{0}")]
    Volume(String),
    /// The data dir is missing or not a folder.
    #[error("data dir {path}: {reason}")]
    DataDir {
        /// The folder given.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Other I/O.
    #[error(transparent)]
    Io(std::io::Error),
}

/// A request that failed: an HTTP status and a one-line message for the page.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{status}: {message}")]
pub struct ApiError {
    /// 400 for a bad parameter, 403/404 for paths, 409 for a superseded frame, 413
    /// for a frame over the work budget, 503 when busy or past the render timeout.
    pub status: StatusCode,
    /// What went wrong, for a person.
    pub message: String,
}

impl ApiError {
    /// A bad parameter (400).
    pub fn bad_request(message: impl Into<String>) -> ApiError {
        ApiError { status: StatusCode::BAD_REQUEST, message: message.into() }
    }
    /// A path outside the data dir (403).
    pub fn forbidden(message: impl Into<String>) -> ApiError {
        ApiError { status: StatusCode::FORBIDDEN, message: message.into() }
    }
    /// Nothing there (404).
    pub fn not_found(message: impl Into<String>) -> ApiError {
        ApiError { status: StatusCode::NOT_FOUND, message: message.into() }
    }
    /// The frame was superseded by a newer request of the same client (409).
    pub fn superseded() -> ApiError {
        ApiError {
            status: StatusCode::CONFLICT,
            message: "superseded by a newer request from the same client".into(),
        }
    }
    /// Too many renders running and queued (503).
    pub fn busy() -> ApiError {
        ApiError {
            status: StatusCode::SERVICE_UNAVAILABLE,
            message: "too many renders in progress; try again".into(),
        }
    }
    /// A frame asking for more work than the server's budget (413).
    pub fn too_much_work(message: impl Into<String>) -> ApiError {
        ApiError { status: StatusCode::PAYLOAD_TOO_LARGE, message: message.into() }
    }
    /// A request past the server's render timeout (503).
    pub fn timed_out(message: impl Into<String>) -> ApiError {
        ApiError { status: StatusCode::SERVICE_UNAVAILABLE, message: message.into() }
    }
    /// A failure on our side (500).
    pub fn internal(message: impl Into<String>) -> ApiError {
        ApiError { status: StatusCode::INTERNAL_SERVER_ERROR, message: message.into() }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::json!({ "error": self.message }).to_string();
        (self.status, [(axum::http::header::CONTENT_TYPE, "application/json")], body)
            .into_response()
    }
}
