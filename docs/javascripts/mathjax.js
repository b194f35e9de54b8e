// MathJax set-up for pymdownx.arithmatex (generic mode): $...$ and $$...$$ in the pages.
// MathJax itself is javascripts/mathjax/tex-svg.js, shipped with the site (tools/docs_hooks.py).
// Besides arithmatex's own elements, the navigation's labels (md-ellipsis) are typeset: a
// heading's math reaches the table of contents as bare \(...\) text.
window.MathJax = {
  tex: { inlineMath: [["\\(", "\\)"]], displayMath: [["\\[", "\\]"]],
         processEscapes: true, processEnvironments: true },
  options: { ignoreHtmlClass: ".*|", processHtmlClass: "arithmatex|md-ellipsis" }
};
document$.subscribe(() => { MathJax.typesetPromise && MathJax.typesetPromise(); });
