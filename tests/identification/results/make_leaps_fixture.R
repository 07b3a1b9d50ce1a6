# Reference best subsets for tests/identification/test_leaps.py.
#
# Run from this folder:   Rscript make_leaps_fixture.R
# Writes leaps_data.csv (the data) and leaps_regsubsets.csv (best subset per size
# with its RSS, from leaps::regsubsets, exhaustive search, intercept forced in).
suppressPackageStartupMessages(library(leaps))
set.seed(20261214)
n <- 200
k <- 12
# correlated candidates: a common factor plus noise, so the subsets are not trivial
f <- rnorm(n)
X <- sapply(seq_len(k), function(j) 0.5 * f + rnorm(n))
colnames(X) <- sprintf("x%02d", seq_len(k))
beta <- c(1.5, 0, 0, -1.0, 0, 0, 0.6, 0, 0, 0, 0.3, 0)
y <- drop(2 + X %*% beta + rnorm(n))
dat <- data.frame(y = y, X)
write.csv(format(dat, digits = 16), "leaps_data.csv", row.names = FALSE, quote = FALSE)

fit <- regsubsets(x = X, y = y, nvmax = k, method = "exhaustive", nbest = 1,
                  intercept = TRUE)
s <- summary(fit)
rows <- lapply(seq_len(k), function(size) {
  vars <- colnames(X)[s$which[size, -1]]
  data.frame(size = size, rss = format(s$rss[size], digits = 16),
             subset = paste(vars, collapse = ";"))
})
# size 0: the intercept-only model
rows <- c(list(data.frame(size = 0, rss = format(sum((y - mean(y))^2), digits = 16),
                          subset = "")), rows)
write.csv(do.call(rbind, rows), "leaps_regsubsets.csv", row.names = FALSE, quote = FALSE)
cat(R.version.string, "\n")
cat("leaps", as.character(packageVersion("leaps")), "\n")
