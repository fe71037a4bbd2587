//! Jobs on threads of their own for the colour detection: the first on the calling thread,
//! each other on a scoped thread; the results in the jobs' order.

use super::VisionError;

/// Runs every job and returns their results in order.
pub fn run_all<'env, T, F>(jobs: Vec<F>) -> Result<Vec<T>, VisionError>
where
    T: Send + 'env,
    F: FnOnce() -> T + Send + 'env,
{
    std::thread::scope(|s| {
        let mut jobs = jobs.into_iter();
        let Some(first) = jobs.next() else {
            return Ok(Vec::new());
        };
        let mut handles = Vec::new();
        for job in jobs {
            let handle = std::thread::Builder::new()
                .name("visarm-detect".into())
                .spawn_scoped(s, job)
                .map_err(|e| VisionError::Worker(format!("cannot start a thread: {e}")))?;
            handles.push(handle);
        }
        let mut out = vec![first()];
        for h in handles {
            out.push(
                h.join()
                    .map_err(|_| VisionError::Worker("a detection thread panicked".into()))?,
            );
        }
        Ok(out)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_the_jobs_order_and_borrow_the_callers_data() {
        let data: Vec<u32> = (0..100).collect();
        let jobs: Vec<_> = data
            .chunks(30)
            .map(|c| move || c.iter().sum::<u32>())
            .collect();
        let sums = run_all(jobs).unwrap();
        assert_eq!(sums, vec![435, 1335, 2235, 945]);
        assert!(run_all(Vec::<fn() -> u32>::new()).unwrap().is_empty());
    }
}
