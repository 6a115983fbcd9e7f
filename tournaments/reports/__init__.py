"""Reports: Rich tables, figures (matplotlib's ``Figure`` API), the HTML report and videos."""
