"""The dashboard's views: functions of the session (state, runners, plot data) that return Panel objects."""
