//! A JSON extractor whose rejections are [`ApiError`]s, so malformed bodies get the same error
//! format as every other failure.

use crate::error::ApiError;
use axum::extract::{FromRequest, Request};

/// Like [`axum::Json`], but rejects with an [`ApiError`] (400 malformed, 415 wrong content type,
/// 413 too large, 422 wrong shape).
#[derive(Debug, Clone, Copy, Default)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    axum::Json<T>: FromRequest<S, Rejection = axum::extract::rejection::JsonRejection>,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let axum::Json(value) = axum::Json::<T>::from_request(req, state).await?;
        Ok(ApiJson(value))
    }
}
