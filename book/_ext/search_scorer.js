// The book's search scorer (Sphinx's html_search_scorer; set by book/_ext/a11y_book.py).
// Sphinx's default scores give an API entry whose name contains the query (11 + 5 points)
// more than a chapter that explains it (5 points a page, 15 in a title), so "Routh" or
// "chattering" listed the API reference first. The weights are Sphinx 7.4's defaults;
// then a chapter page (notebooks/ch*, book/ch*) gains 2 points, so that among pages that
// all mention a term the chapters come before the front and back matter; a glossary entry
// (its index entry scores up to 100 points when the query is the whole term) loses 100, to
// come after the chapters that use the term; and every result on the API reference page
// loses 40, below any page of prose (the reference is one page per layer, book/api/*).
var Scorer = {
  score: (result) => {
    const [docname, , , , score] = result;
    if (docname === "book/api" || docname.startsWith("book/api/")) return score - 40;
    if (docname === "book/glossary") return score - 100;
    return /^(notebooks|book)\/ch/.test(docname) ? score + 2 : score;
  },
  objNameMatch: 11,
  objPartialMatch: 6,
  objPrio: { 0: 15, 1: 5, 2: -5 },
  objPrioDefault: 0,
  title: 15,
  partialTitle: 7,
  term: 5,
  partialTerm: 2,
};
