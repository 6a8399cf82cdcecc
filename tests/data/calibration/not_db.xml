<?xml version="1.0"?>
<calibration><laser id="0"/></calibration>
