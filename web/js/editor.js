// The playground's code editors: CodeMirror 6 for WGSL (a small stream-mode highlighter) and
// JSON, with diagnostics pushed in from the page (naga's, placed by the wasm module).
import { EditorView, basicSetup } from 'codemirror';
import { EditorState } from '@codemirror/state';
import { StreamLanguage, HighlightStyle, syntaxHighlighting, ensureSyntaxTree } from '@codemirror/language';
import { json } from '@codemirror/lang-json';
import { setDiagnostics, lintGutter, diagnosticCount } from '@codemirror/lint';
import { tags } from '@lezer/highlight';

const keywords = new Set(('alias break case const const_assert continue continuing default diagnostic discard else enable ' +
  'fn for if let loop override requires return struct switch var while true false').split(' '));
const types = new Set(('bool f16 f32 i32 u32 vec2 vec3 vec4 vec2f vec3f vec4f vec2i vec3i vec4i vec2u vec3u vec4u ' +
  'mat2x2 mat2x3 mat2x4 mat3x2 mat3x3 mat3x4 mat4x2 mat4x3 mat4x4 mat3x3f mat4x4f array atomic ptr sampler ' +
  'sampler_comparison texture_2d texture_cube texture_depth_2d texture_storage_2d uniform storage function private workgroup').split(' '));

const wgsl = StreamLanguage.define({
  name: 'wgsl',
  startState: () => ({ blockDepth: 0 }),
  token(stream, state) {
    if (state.blockDepth > 0) {
      while (!stream.eol()) {
        if (stream.match('/*')) state.blockDepth++;
        else if (stream.match('*/')) { state.blockDepth--; if (state.blockDepth === 0) break; }
        else stream.next();
      }
      return 'comment';
    }
    if (stream.eatSpace()) return null;
    if (stream.match('//')) { stream.skipToEnd(); return 'comment'; }
    if (stream.match('/*')) { state.blockDepth = 1; return 'comment'; }
    if (stream.match(/^@[A-Za-z_]\w*/)) return 'meta';
    if (stream.match(/^(0[xX][0-9a-fA-F]+|\d+\.?\d*([eE][+-]?\d+)?|\.\d+([eE][+-]?\d+)?)[iuhf]?/)) return 'number';
    if (stream.match(/^[A-Za-z_]\w*/)) {
      const w = stream.current();
      if (keywords.has(w)) return 'keyword';
      if (types.has(w)) return 'typeName';
      // A stream token names a tag, then its modifiers (`name.modifier`): a modifier alone
      // ("function") is no tag (Lezer warns "Modifier function used at start of tag").
      if (/^[A-Z][A-Z0-9_]+$/.test(w)) return 'name.constant';
      return stream.peek() === '(' ? 'variableName.function' : 'variableName';
    }
    stream.next();
    return 'operator';
  },
  languageData: { commentTokens: { line: '//', block: { open: '/*', close: '*/' } } },
});

const style = HighlightStyle.define([
  { tag: tags.comment, color: '#6a737d', fontStyle: 'italic' },
  { tag: tags.keyword, color: '#b3467c' },
  { tag: tags.typeName, color: '#2f6f9f' },
  { tag: tags.meta, color: '#8a6d00' },
  { tag: tags.number, color: '#1a7f37' },
  { tag: tags.constant(tags.name), color: '#8250df' },
  { tag: tags.function(tags.variableName), color: '#6f42c1' },
]);

const theme = EditorView.theme({
  '&': { height: '100%', fontSize: '12.5px' },
  '.cm-scroller': { fontFamily: 'ui-monospace, SFMono-Regular, Menlo, Consolas, monospace' },
});

// Each editor lives in a shadow root: there CodeMirror's style-mod uses a constructed style
// sheet instead of a <style> element, which the server's Content-Security-Policy
// (style-src 'self', no 'unsafe-inline') would block.
const hostSheet = new CSSStyleSheet();
hostSheet.replaceSync(':host { display: block; } .mount { height: 100%; }');

function makeEditor(host, doc, language, onChange) {
  const shadow = host.shadowRoot || host.attachShadow({ mode: 'open' });
  shadow.adoptedStyleSheets = [hostSheet];
  const parent = document.createElement('div');
  parent.className = 'mount';
  shadow.replaceChildren(parent);
  const view = new EditorView({
    root: shadow,
    parent,
    state: EditorState.create({
      doc,
      extensions: [
        basicSetup, language, lintGutter(), theme,
        EditorView.updateListener.of((u) => { if (u.docChanged && !u.transactions.some((t) => t.isUserEvent('shadelab.set'))) onChange(u.state.doc.toString()); }),
      ],
    }),
  });
  return {
    view,
    text: () => view.state.doc.toString(),
    // Replaces the text without calling onChange (the page already knows it).
    setText(text) {
      if (text === view.state.doc.toString()) return;
      view.dispatch({ changes: { from: 0, to: view.state.doc.length, insert: text }, userEvent: 'shadelab.set' });
    },
    // Replaces the text as if the user had typed it (onChange runs).
    replaceAsUser(text) {
      view.dispatch({ changes: { from: 0, to: view.state.doc.length, insert: text }, userEvent: 'input.paste' });
    },
    // diagnostics: [{from, to, message, severity?}] in UTF-16 offsets.
    setDiagnostics(list) {
      const len = view.state.doc.length;
      const ds = list.map((d) => {
        const from = Math.max(0, Math.min(d.from, len));
        return { from, to: Math.max(from, Math.min(d.to ?? from, len)), message: d.message, severity: d.severity || 'error' };
      });
      view.dispatch(setDiagnostics(view.state, ds));
    },
    // The 1-based line of a UTF-16 offset, as the editor counts lines.
    lineAt: (offset) => view.state.doc.lineAt(Math.min(offset, view.state.doc.length)).number,
    // The UTF-16 offset where that line starts.
    lineStart: (offset) => view.state.doc.lineAt(Math.min(offset, view.state.doc.length)).from,
    hasFocus: () => view.hasFocus,
    diagnosticCount: () => diagnosticCount(view.state),
    // The UTF-16 range of the value at a JSON path (['lights', 0, 'position']) in a JSON
    // editor's text, from its syntax tree; where the path goes further than the text, the
    // deepest value it reaches (a missing field is marked on its object). A parser message's
    // "line L column C" places a syntax error. null when nothing can be placed.
    locate(path, message = '') {
      const state = view.state;
      const at = /line (\d+) column (\d+)/.exec(message);
      if (at && (path.length === 0)) {
        const line = state.doc.line(Math.max(1, Math.min(Number(at[1]), state.doc.lines)));
        const from = Math.min(line.to, line.from + Math.max(0, Number(at[2]) - 1));
        return { from, to: Math.min(line.to, from + 1) };
      }
      const tree = ensureSyntaxTree(state, state.doc.length, 200);
      if (!tree) return null;
      const VALUES = new Set(['Object', 'Array', 'String', 'Number', 'True', 'False', 'Null']);
      let node = tree.topNode.firstChild;
      while (node && !VALUES.has(node.name)) node = node.nextSibling;
      for (const seg of path) {
        if (!node) break;
        let next = null;
        for (let c = node.firstChild; c && !next; c = c.nextSibling) {
          if (node.name === 'Object' && c.name === 'Property' && typeof seg === 'string') {
            const key = c.firstChild;
            let name = null;
            try { name = JSON.parse(state.sliceDoc(key.from, key.to)); } catch { /* a broken key */ }
            if (name === seg) next = c.lastChild && VALUES.has(c.lastChild.name) ? c.lastChild : c;
          }
        }
        if (!next && node.name === 'Array' && typeof seg === 'number') {
          let i = 0;
          for (let c = node.firstChild; c && !next; c = c.nextSibling) if (VALUES.has(c.name) && i++ === seg) next = c;
        }
        if (!next) break;
        node = next;
      }
      return node ? { from: node.from, to: node.to } : null;
    },
    // Scrolls a UTF-16 offset into view where it is out of sight, cursor and focus left be
    // (the first diagnostic, where a person looks for it).
    reveal(offset) {
      const at = Math.min(offset, view.state.doc.length);
      view.dispatch({ effects: EditorView.scrollIntoView(at, { y: 'nearest' }) });
    },
    // Puts the cursor at a UTF-16 offset and scrolls it into view.
    goto(offset) {
      const at = Math.min(offset, view.state.doc.length);
      view.dispatch({ selection: { anchor: at }, effects: EditorView.scrollIntoView(at, { y: 'center' }) });
      view.focus();
    },
  };
}

export const createWgslEditor = (parent, doc, onChange) => makeEditor(parent, doc, [wgsl, syntaxHighlighting(style)], onChange);
export const createJsonEditor = (parent, doc, onChange) => makeEditor(parent, doc, json(), onChange);
