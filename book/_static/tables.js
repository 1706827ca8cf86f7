// Each table cell learns the name of its column (data-label), which the phone layout of book.css shows in front of
// it when a row is drawn as a block. Header cells spanning several columns name each of them.
document.addEventListener("DOMContentLoaded", () => {
  for (const table of document.querySelectorAll(".bd-article table")) {
    const head = table.tHead;
    if (!head || !head.rows.length) continue;
    const names = [];
    for (const row of head.rows) {  // the last non-empty name of each column, over the header's rows
      let column = 0;
      for (const cell of row.cells) {
        const text = cell.textContent.trim();
        for (let k = 0; k < (cell.colSpan || 1); k++, column++) if (text) names[column] = text;
      }
    }
    for (const body of table.tBodies) {
      for (const row of body.rows) {
        let column = 0;
        for (const cell of row.cells) {
          const name = names[column];
          if (name && !cell.hasAttribute("data-label")) cell.setAttribute("data-label", name);
          column += cell.colSpan || 1;
        }
      }
    }
  }
});
