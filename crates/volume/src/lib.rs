//! meniscus-volume (work in progress).
